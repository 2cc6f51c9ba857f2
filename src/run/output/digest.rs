//! The checksum every table carries in its metadata and its checkpoint (SHA-256 of its bytes,
//! with its row count): `--resume`, `merge` and `--from-samples` recompute it and refuse a
//! table whose bytes are not those its metadata describes.

use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// SHA-256 of `bytes` as 64 hexadecimal digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// A running SHA-256 over a table written in parts.
#[derive(Clone, Default)]
pub struct Running(Sha256);

impl std::fmt::Debug for Running {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Running({})", self.hex())
    }
}

impl Running {
    pub fn update(&mut self, bytes: &[u8]) {
        self.0.update(bytes);
    }
    /// The digest of everything fed so far (the running state goes on).
    pub fn hex(&self) -> String {
        hex(&self.0.clone().finalize())
    }
    /// Feeds bytes `from..to` of the file at `path`.
    pub fn update_from_file(&mut self, path: &Path, from: u64, to: u64) -> std::io::Result<()> {
        use std::io::{Seek, SeekFrom};
        let mut f = std::fs::File::open(path)?;
        f.seek(SeekFrom::Start(from))?;
        let mut left = to.saturating_sub(from);
        let mut buf = vec![0u8; 1 << 16];
        while left > 0 {
            let n = f.read(&mut buf[..left.min(1 << 16) as usize])?;
            if n == 0 {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::UnexpectedEof,
                    format!("ends {left} bytes before the {to} its checkpoint records"),
                ));
            }
            self.0.update(&buf[..n]);
            left -= n as u64;
        }
        Ok(())
    }
}

/// A table's metadata (a JSON object) with the table's checksum and length in it:
/// `table_sha256` and `table_bytes`. Text that is not a JSON object is returned as it is.
pub fn with_table_digest(meta: &[u8], table_sha256: &str, table_bytes: u64) -> Vec<u8> {
    match serde_json::from_slice::<serde_json::Map<String, serde_json::Value>>(meta) {
        Ok(mut m) => {
            insert(&mut m, table_sha256, table_bytes);
            super::meta::to_json(&m).into_bytes()
        }
        Err(_) => meta.to_vec(),
    }
}

/// Checks a table's bytes against the checksum its metadata records (`what` names the table
/// in the message): a table without one, or with other bytes, is refused (exit 2).
pub fn verify_table(
    what: &str,
    table: &[u8],
    meta: &serde_json::Map<String, serde_json::Value>,
    meta_path: &Path,
) -> Result<(), crate::Error> {
    let recorded = meta.get("table_sha256").and_then(|v| v.as_str());
    let Some(recorded) = recorded else {
        return Err(crate::Error::input(format!(
            "{what}: {} records no table_sha256, so its bytes cannot be checked; write it again with this version",
            meta_path.display()
        )));
    };
    let actual = sha256_hex(table);
    let len = meta.get("table_bytes").and_then(|v| v.as_u64());
    if len.is_some_and(|n| n != table.len() as u64) || actual != recorded {
        let size = match len {
            Some(n) if n != table.len() as u64 => {
                format!(" ({} bytes where {n} were written)", table.len())
            }
            _ => String::new(),
        };
        return Err(crate::Error::input(format!(
            "{what}: its bytes are not those {} records (SHA-256 {actual}, recorded {recorded}){size}: the table is incomplete or was edited since it was written",
            meta_path.display()
        )));
    }
    Ok(())
}

/// Records a written table's checksum and length in its metadata fields (`table_sha256`,
/// `table_bytes`), from the file's bytes.
pub fn record_file(
    fields: &mut serde_json::Map<String, serde_json::Value>,
    path: &Path,
) -> std::io::Result<()> {
    let len = std::fs::metadata(path)?.len();
    insert(fields, &file_sha256(path)?, len);
    Ok(())
}

/// The two fields every table's metadata carries about its bytes.
fn insert(fields: &mut serde_json::Map<String, serde_json::Value>, sha256: &str, bytes: u64) {
    fields.insert("table_sha256".into(), sha256.into());
    fields.insert("table_bytes".into(), bytes.into());
}

/// SHA-256 of a whole file.
pub fn file_sha256(path: &Path) -> std::io::Result<String> {
    let len = std::fs::metadata(path)?.len();
    let mut r = Running::default();
    r.update_from_file(path, 0, len)?;
    Ok(r.hex())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_known_digests() {
        // FIPS 180-2's examples.
        assert_eq!(
            super::sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        let mut r = super::Running::default();
        r.update(b"a");
        r.update(b"bc");
        assert_eq!(r.hex(), super::sha256_hex(b"abc"));
        assert_eq!(
            super::sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }
}
