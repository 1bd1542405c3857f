//! Refusing work that cannot fit: a request whose arrays would exceed the machine's memory
//! gets one clear error with the size it would need, instead of an abort in the allocator
//! (Rust's out-of-memory handler cannot be caught).

use crate::{Error, Result};

/// Bytes of `n` f64 values (saturating).
pub fn f64_bytes(n: u128) -> u128 {
    n.saturating_mul(8)
}

/// The machine's physical memory in bytes (`MemTotal` of /proc/meminfo), or `None` where
/// that is not known (then only sizes beyond the address space are refused).
pub fn physical_memory() -> Option<u128> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u128 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// A human size: 1.5 GiB, 3.0 PiB.
pub fn human(bytes: u128) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB", "ZiB", "YiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", units[u])
    }
}

/// Err([`Error::Invalid`]) naming `what` and the size when `bytes` exceed the machine's
/// memory (or the address space).
pub fn ensure_fits(bytes: u128, what: &str) -> Result<()> {
    let limit = physical_memory()
        .unwrap_or(isize::MAX as u128)
        .min(isize::MAX as u128);
    if bytes > limit {
        return Err(Error::invalid(format!(
            "{what} would need {} of memory, more than this machine's {}",
            human(bytes),
            human(limit)
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_as_humans_write_them() {
        assert_eq!(human(512), "512 B");
        assert_eq!(human(1536), "1.5 KiB");
        assert_eq!(human(3 << 50), "3.0 PiB");
    }

    #[test]
    fn what_cannot_fit_is_refused_with_its_size() {
        assert!(ensure_fits(1 << 20, "a MiB").is_ok());
        let e = ensure_fits(f64_bytes(1 << 60), "the plan").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("the plan would need 8.0 EiB"), "{msg}");
        assert!(matches!(e, Error::Invalid(_)));
    }
}
