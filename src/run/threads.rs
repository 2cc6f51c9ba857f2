//! The CPU reference's thread count from the environment, checked before rayon builds its pool.
//!
//! rayon reads `RAYON_NUM_THREADS` (and, where that is unset or not a number, the older
//! `RAYON_RS_NUM_CPUS`) when its global pool is first used, and ignores a value that is not a
//! whole number. A huge one (`100000`) is taken as asked: a run then spends a minute spawning
//! threads and panics when the system refuses one more. Both variables are read here first:
//!
//! * unset, empty or `0`: rayon's default, one thread per available core (rayon's own meaning
//!   of 0 and of an empty value, kept);
//! * a whole number 1 to [`MAX_THREADS`]: that many threads;
//! * anything else (a sign, a fraction, spaces, text, a number past the cap, a value that is
//!   not UTF-8): refused as bad input, naming the variable, the value and the range.

use crate::error::Error;

/// The most threads the CPU reference may be given. Its work is compute-bound (every instance
/// an independent integration), so threads past the cores only share them; 1024 is above the
/// hardware threads of one large server (2 × 128 cores × 2 threads = 512) and far below where
/// spawning fails (each thread reserves a 2 MiB stack: 1024 of them 2 GiB of address space;
/// 100 000 of them 200 GiB, past what a system lets one process map).
pub const MAX_THREADS: usize = 1024;

/// The variables rayon reads, in the order it reads them.
pub const VARIABLES: [&str; 2] = ["RAYON_NUM_THREADS", "RAYON_RS_NUM_CPUS"];

/// Checks one variable's value (`None`: unset); returns the thread count it asks for (`None`:
/// rayon's default).
pub fn check_thread_count(
    name: &str,
    value: Option<&std::ffi::OsStr>,
) -> Result<Option<usize>, Error> {
    let Some(value) = value else {
        return Ok(None);
    };
    let refuse = |shown: String| {
        Error::input(format!(
            "{name}={shown} is not allowed; expected a whole number of threads with 1 ≤ {name} ≤ {MAX_THREADS} (unset, empty or 0: one per core)"
        ))
    };
    let text = value
        .to_str()
        .ok_or_else(|| refuse(format!("{value:?} (not UTF-8)")))?;
    if text.is_empty() {
        return Ok(None);
    }
    // Digits only: `+4`, ` 4` and `4.0` are not what rayon parses, and it would ignore them.
    if !text.bytes().all(|b| b.is_ascii_digit()) {
        return Err(refuse(format!("{text:?}")));
    }
    match text.parse::<usize>() {
        Ok(0) => Ok(None),
        Ok(n) if n <= MAX_THREADS => Ok(Some(n)),
        _ => Err(refuse(text.to_string())),
    }
}

/// Checks both variables rayon reads in this process's environment.
pub fn check_environment() -> Result<(), Error> {
    for name in VARIABLES {
        check_thread_count(name, std::env::var_os(name).as_deref())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::OsStr;

    #[test]
    fn thread_counts_are_whole_numbers_up_to_the_cap() {
        let check = |v: &str| check_thread_count("RAYON_NUM_THREADS", Some(OsStr::new(v)));
        assert_eq!(check_thread_count("RAYON_NUM_THREADS", None), Ok(None));
        assert_eq!(check(""), Ok(None));
        assert_eq!(check("0"), Ok(None));
        assert_eq!(check("1"), Ok(Some(1)));
        assert_eq!(check("016"), Ok(Some(16)));
        assert_eq!(check("1024"), Ok(Some(1024)));
        for bad in [
            "1025",
            "100000",
            "18446744073709551616",
            "-1",
            "+4",
            " 4",
            "4 ",
            "4.0",
            "four",
            "1e3",
        ] {
            let e = check(bad).unwrap_err();
            assert_eq!(e.kind, crate::error::ErrorKind::Input, "{bad}");
            assert!(
                e.message.starts_with("RAYON_NUM_THREADS=")
                    && e.message.contains(bad.trim())
                    && e.message.contains("1 ≤ RAYON_NUM_THREADS ≤ 1024"),
                "{bad}: {}",
                e.message
            );
        }
        #[cfg(unix)]
        {
            use std::os::unix::ffi::OsStrExt;
            let e = check_thread_count("RAYON_RS_NUM_CPUS", Some(OsStr::from_bytes(b"\xff4")))
                .unwrap_err();
            assert!(e.message.contains("not UTF-8"), "{}", e.message);
        }
    }
}
