//! `--params` CSVs: a header of canonical parameter names, one instance per row, every value
//! checked against its bounds; the rows replace a scenario's sweep.

use super::check_consistency;
use super::keys::lookup_param;
use crate::error::Error;
use crate::params::{Param, ParamValues};
use std::path::Path;

/// Reads a `--params` CSV: a header of canonical parameter names, one instance per row. Values
/// missing from the CSV come from `base` (the scenario's fixed values and the defaults).
pub fn read_params_csv(
    path: &Path,
    base: &ParamValues,
) -> Result<(Vec<Param>, Vec<ParamValues>), Error> {
    let file = crate::error::open_input(path, "--params")?;
    let where_ = path.display().to_string();
    let quotes = std::rc::Rc::new(std::cell::Cell::new(QuoteScan::default()));
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(Scanned {
            inner: file,
            scan: quotes.clone(),
        });
    let unterminated = |scan: QuoteScan| {
        scan.unterminated().map(|line| {
            Error::input(format!(
                "{where_}: line {line}: a quoted field opens here and its closing quote never comes (unterminated quote); close it or remove the quote"
            ))
        })
    };
    let headers = reader.headers().cloned();
    // A quote left open swallows the rest of the file into one field: say so rather than
    // reporting the field it made.
    if let Some(e) = unterminated(quotes.get()) {
        return Err(e);
    }
    let headers =
        headers.map_err(|e| Error::input(format!("{where_}: cannot read the header: {e}")))?;
    let mut columns = Vec::new();
    for h in headers.iter() {
        let p = lookup_param("", h).map_err(|e| e.context(format!("{where_}: header")))?;
        if columns.contains(&p) {
            return Err(Error::input(format!(
                "{where_}: header: column `{h}` appears twice"
            )));
        }
        columns.push(p);
    }
    if columns.is_empty() {
        return Err(Error::input(format!(
            "{where_}: the header names no parameter"
        )));
    }
    let mut rows = Vec::new();
    for (n, record) in reader.records().enumerate() {
        let row = n + 1;
        // The record an open quote ran to the end of the file is no row of the table.
        if let Some(e) = unterminated(quotes.get()) {
            return Err(e);
        }
        let record =
            record.map_err(|e| Error::input(format!("{where_}: row {row}: malformed CSV: {e}")))?;
        if record.len() != columns.len() {
            return Err(Error::input(format!(
                "{where_}: row {row}: has {} fields, the header has {}",
                record.len(),
                columns.len()
            )));
        }
        let mut values = *base;
        for (field, &p) in record.iter().zip(&columns) {
            let v: f64 = field.parse().map_err(|_| {
                Error::input(format!(
                    "{where_}: row {row}: `{}` = {field:?} is not a number (allowed: {} ≤ {} ≤ {} {})",
                    p.name(),
                    p.spec().min,
                    p.name(),
                    p.spec().max,
                    p.spec().unit
                ))
            })?;
            p.spec()
                .check(v)
                .map_err(|e| Error::input(format!("{where_}: row {row}: {e}")))?;
            values[p] = v;
        }
        check_consistency(&values).map_err(|e| e.context(format!("{where_}: row {row}")))?;
        rows.push(values);
    }
    if let Some(e) = unterminated(quotes.get()) {
        return Err(e);
    }
    if rows.is_empty() {
        return Err(Error::input(format!("{where_}: has a header but no rows")));
    }
    Ok((columns, rows))
}

/// Where a CSV's bytes leave its quoting, read as the `csv` reader reads them: a quote opens a
/// quoted field only at the start of a field, `""` inside one is a quote, and a quoted field
/// runs over line ends until its closing quote. The reader itself takes the end of the file as
/// the end of an open quoted field, so a missing closing quote would pass as data.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct QuoteScan {
    state: QuoteState,
    /// Line (from 1) of the byte being read.
    line: u64,
    /// Line where the open quoted field began.
    opened: u64,
    /// Bytes seen.
    seen: u64,
    /// Bytes of a UTF-8 byte-order mark at the start (not part of the first field).
    bom: u8,
    /// The file has ended.
    ended: bool,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
enum QuoteState {
    #[default]
    FieldStart,
    Unquoted,
    Quoted,
    /// A quote inside a quoted field: it closes the field, or a second one makes a quote.
    QuoteInQuoted,
}

impl QuoteScan {
    fn feed(&mut self, bytes: &[u8]) {
        use QuoteState::*;
        for &b in bytes {
            self.seen += 1;
            if self.line == 0 {
                self.line = 1;
            }
            const BOM: [u8; 3] = [0xEF, 0xBB, 0xBF];
            let at = self.bom as usize;
            if at < 3 && self.seen == at as u64 + 1 && b == BOM[at] {
                self.bom += 1;
                continue;
            }
            self.state = match (self.state, b) {
                (FieldStart, b'"') => {
                    self.opened = self.line;
                    Quoted
                }
                (Quoted, b'"') => QuoteInQuoted,
                (Quoted, _) => Quoted,
                (QuoteInQuoted, b'"') => Quoted,
                (_, b',' | b'\n' | b'\r') => FieldStart,
                (_, _) => Unquoted,
            };
            if b == b'\n' {
                self.line += 1;
            }
        }
    }

    /// The line where a quoted field opens that the end of the file leaves open.
    fn unterminated(&self) -> Option<u64> {
        (self.ended && self.state == QuoteState::Quoted).then_some(self.opened)
    }
}

/// A reader that scans the bytes it passes on ([`QuoteScan`]).
struct Scanned<R> {
    inner: R,
    scan: std::rc::Rc<std::cell::Cell<QuoteScan>>,
}

impl<R: std::io::Read> std::io::Read for Scanned<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let mut scan = self.scan.get();
        scan.feed(&buf[..n]);
        scan.ended |= n == 0 && !buf.is_empty();
        self.scan.set(scan);
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(text: &str) -> Option<u64> {
        let mut s = QuoteScan::default();
        // In pieces, as a reader hands them over.
        for piece in text.as_bytes().chunks(3) {
            s.feed(piece);
        }
        s.ended = true;
        s.unterminated()
    }

    #[test]
    fn an_unterminated_quote_is_found_on_its_line_and_closed_ones_are_not() {
        assert_eq!(scan("mu\n0.3\n"), None);
        assert_eq!(scan("mu,b\n\"0.3\",2\n"), None);
        // A quoted field may run over a line end and hold a doubled quote.
        assert_eq!(scan("mu\n\"0.\n3\"\n\"a\"\"b\"\n"), None);
        // A quote inside an unquoted field is a character, as the csv reader reads it.
        assert_eq!(scan("mu\n0.3\"\n"), None);
        assert_eq!(scan("mu\n0.3\n\"0.4\n0.5\n"), Some(3));
        assert_eq!(scan("\"mu\n0.3\n"), Some(1));
        assert_eq!(scan("mu,b\r\n0.3,\"2\r\n"), Some(2));
        assert_eq!(scan("\u{feff}\"mu\n0.3\n"), Some(1));
        assert_eq!(scan("mu\n\"0.3\"\"\n"), Some(2));
        // The reader has not reached the end: the field may yet close.
        let mut s = QuoteScan::default();
        s.feed(b"mu\n\"0.3");
        assert_eq!(s.unterminated(), None);
    }
}
