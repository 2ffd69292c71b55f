//! Reading input files within limits: a regular file (not a device or a pipe) of at most
//! a given size, so a hostile path cannot make a run read without end.

use std::io::Read;
use std::path::Path;

/// Reads a regular file of at most `limit` bytes as text.
pub fn read_limited(path: &Path, limit: u64) -> Result<String, String> {
    let bytes = read_bytes_limited(path, limit)?;
    String::from_utf8(bytes).map_err(|_| format!("{}: not a UTF-8 text file", path.display()))
}

/// Reads a regular file of at most `limit` bytes.
pub fn read_bytes_limited(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let name = path.display();
    let meta = std::fs::metadata(path).map_err(|e| format!("{name}: {e}"))?;
    if !meta.is_file() {
        return Err(format!("{name}: not a regular file"));
    }
    if meta.len() > limit {
        return Err(format!(
            "{name}: {} bytes, more than the limit of {limit}",
            meta.len()
        ));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(limit + 1).read_to_end(&mut bytes))
        .map_err(|e| format!("{name}: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!("{name}: more than the limit of {limit} bytes"));
    }
    Ok(bytes)
}
