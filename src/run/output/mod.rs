//! What a run writes: the result table ([`csv`]), its metadata sidecar ([`meta`]) and the
//! files they go to ([`file`]).

pub mod csv;
pub mod digest;
pub mod file;
pub mod guard;
pub mod meta;
pub mod parquet;

pub use self::csv::{format_result, format_value, Columns, ResultWriter};
pub use file::{
    claim_in_dir, commit_together, prepare_dir, read_regular, same_file, write_atomically,
    write_pair, OutputFile, MAX_METADATA_BYTES,
};
pub use meta::{metadata_path, run_metadata, RunRecord};

/// A step or other small quantity for people to read: six significant digits, trailing zeros
/// dropped (3.33333e-5, not 3.3333333333333335e-5; 5e-5, not 5.00000e-5).
pub fn short_float(x: f64) -> String {
    let s = format!("{x:.5e}");
    match s.split_once('e') {
        Some((mantissa, exp)) if mantissa.contains('.') => {
            let m = mantissa.trim_end_matches('0').trim_end_matches('.');
            format!("{m}e{exp}")
        }
        _ => s,
    }
}

#[cfg(test)]
mod short_float_tests {
    #[test]
    fn six_digits_without_trailing_zeros() {
        assert_eq!(super::short_float(1.0 / 30000.0), "3.33333e-5");
        assert_eq!(super::short_float(5e-5), "5e-5");
        assert_eq!(super::short_float(2.5e-5), "2.5e-5");
        assert_eq!(super::short_float(1.0), "1e0");
    }
}
