//! The result table as Parquet (`--format parquet`, or an `.parquet` output): the CSV's columns
//! with types (`instance` int64; case, control, the modes and `status` UTF-8 strings; the
//! parameters, `dt` and the metrics doubles, a metric null where its CSV cell is empty), the
//! units in the file's key-value metadata (`frictionmap.units`, a JSON object), one row group
//! per streamed batch, so a million-row run never holds its table in memory. A value is the
//! number its CSV cell prints (the digits the backend's arithmetic carries), so the two formats
//! hold the same values.

use super::csv::{format_result, prefix_header, row_prefix, Columns, Rows};
use crate::engine::batch::{InstanceResult, InstanceSpec};
use crate::run::backend::Precision;
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use std::io::Write;
use std::sync::Arc;

/// The table's rows into a Parquet file, a row group per batch.
pub struct ParquetRows<W: Write + Send> {
    writer: Option<SerializedFileWriter<W>>,
    columns: Columns,
    precision: Precision,
    /// How many of the prefix columns are strings (the rest are parameters).
    strings: usize,
    next_row: usize,
}

/// The row group's next column (the schema has one for each the writer fills).
fn next_column<'a, W: Write + Send>(
    rg: &'a mut parquet::file::writer::SerializedRowGroupWriter<'_, W>,
) -> Result<parquet::file::writer::SerializedColumnWriter<'a>, csv::Error> {
    rg.next_column().map_err(failed)?.ok_or_else(|| {
        failed(parquet::errors::ParquetError::General(
            "more columns written than the schema has".into(),
        ))
    })
}

fn failed(e: parquet::errors::ParquetError) -> csv::Error {
    csv::Error::from(std::io::Error::other(format!("writing Parquet: {e}")))
}

impl<W: Write + Send> ParquetRows<W> {
    pub fn new(
        w: W,
        columns: &Columns,
        precision: Precision,
    ) -> Result<ParquetRows<W>, csv::Error> {
        let prefix = prefix_header(columns);
        let strings = prefix.len() - columns.params.len();
        let mut fields = vec!["required int64 instance;".to_string()];
        for (i, name) in prefix.iter().enumerate() {
            fields.push(if i < strings {
                format!("required binary {name} (UTF8);")
            } else {
                format!("required double {name};")
            });
        }
        fields.push("required double dt;".into());
        for m in &columns.metrics {
            fields.push(format!("optional double {};", m.name()));
        }
        fields.push("required binary status (UTF8);".into());
        let message = format!("message frictionmap {{ {} }}", fields.join(" "));
        let schema =
            Arc::new(parquet::schema::parser::parse_message_type(&message).map_err(failed)?);
        let mut units = serde_json::Map::new();
        units.insert("dt".into(), "s".into());
        for p in &columns.params {
            units.insert(p.name().into(), p.spec().unit.into());
        }
        for m in &columns.metrics {
            units.insert(m.name().into(), m.unit().into());
        }
        let props = WriterProperties::builder()
            .set_key_value_metadata(Some(vec![
                parquet::file::metadata::KeyValue::new(
                    "frictionmap.units".into(),
                    serde_json::Value::Object(units).to_string(),
                ),
                parquet::file::metadata::KeyValue::new(
                    "frictionmap.version".into(),
                    env!("CARGO_PKG_VERSION").to_string(),
                ),
            ]))
            .build();
        let writer = SerializedFileWriter::new(w, schema, Arc::new(props)).map_err(failed)?;
        Ok(ParquetRows {
            writer: Some(writer),
            columns: columns.clone(),
            precision,
            strings,
            next_row: 0,
        })
    }

    /// Numbers the rows from instance `first` on (a shard of a larger run).
    pub fn starting_at(mut self, first: usize) -> Self {
        self.next_row = first;
        self
    }

    /// Writes the footer; returns the sink.
    pub fn finish(mut self) -> Result<W, csv::Error> {
        let w = self.writer.take().expect("finished once");
        w.into_inner().map_err(failed)
    }
}

impl<W: Write + Send> Rows for ParquetRows<W> {
    fn write(
        &mut self,
        instances: &[InstanceSpec],
        results: &[InstanceResult],
    ) -> Result<(), csv::Error> {
        if instances.is_empty() {
            return Ok(());
        }
        let n = instances.len();
        let prefixes: Vec<Vec<String>> = instances
            .iter()
            .map(|i| row_prefix(i, &self.columns))
            .collect();
        let number = |v: f64| format_result(v, self.precision).parse::<f64>().unwrap_or(v);
        let writer = self.writer.as_mut().expect("not finished");
        let mut rg = writer.next_row_group().map_err(failed)?;
        // instance
        let ids: Vec<i64> = (0..n).map(|k| (self.next_row + k) as i64).collect();
        let mut c = next_column(&mut rg)?;
        c.typed::<Int64Type>()
            .write_batch(&ids, None, None)
            .map_err(failed)?;
        c.close().map_err(failed)?;
        // case, control, modes (strings), then the parameters (doubles)
        let width = prefixes.first().map_or(0, Vec::len);
        for j in 0..width {
            let mut c = next_column(&mut rg)?;
            if j < self.strings {
                let v: Vec<ByteArray> = prefixes
                    .iter()
                    .map(|r| ByteArray::from(r[j].as_str()))
                    .collect();
                c.typed::<ByteArrayType>()
                    .write_batch(&v, None, None)
                    .map_err(failed)?;
            } else {
                let p = self.columns.params[j - self.strings];
                let v: Vec<f64> = instances.iter().map(|i| i.params[p]).collect();
                c.typed::<DoubleType>()
                    .write_batch(&v, None, None)
                    .map_err(failed)?;
            }
            c.close().map_err(failed)?;
        }
        // dt
        let dts: Vec<f64> = results.iter().map(|r| r.dt).collect();
        let mut c = next_column(&mut rg)?;
        c.typed::<DoubleType>()
            .write_batch(&dts, None, None)
            .map_err(failed)?;
        c.close().map_err(failed)?;
        // metrics: a definition level of 0 is null (an empty CSV cell)
        for m in &self.columns.metrics {
            let cells: Vec<Option<f64>> = results.iter().map(|r| r.metrics[m.index()]).collect();
            let values: Vec<f64> = cells.iter().flatten().map(|&v| number(v)).collect();
            let levels: Vec<i16> = cells.iter().map(|v| i16::from(v.is_some())).collect();
            let mut c = next_column(&mut rg)?;
            c.typed::<DoubleType>()
                .write_batch(&values, Some(&levels), None)
                .map_err(failed)?;
            c.close().map_err(failed)?;
        }
        // status
        let status: Vec<ByteArray> = results
            .iter()
            .map(|r| ByteArray::from(r.status.name()))
            .collect();
        let mut c = next_column(&mut rg)?;
        c.typed::<ByteArrayType>()
            .write_batch(&status, None, None)
            .map_err(failed)?;
        c.close().map_err(failed)?;
        rg.close().map_err(failed)?;
        self.next_row += n;
        Ok(())
    }
}
