//! Reading an input document (a case file, a flat request, a scenario, parameters, gains, LQR
//! weights): a file, or standard input for `-`, as UTF-8 text of at most
//! [`MAX_DOCUMENT_BYTES`], refused before it is parsed when larger.

use std::io::Read;
use std::path::Path;

/// Largest input document (bytes): 64 MiB, some 200 000 cases of two links, far beyond any
/// hand-written file; a larger one is refused before it is read whole.
pub const MAX_DOCUMENT_BYTES: u64 = 64 << 20;

/// A document that could not be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cannot read {what}: {reason}")]
pub struct ReadError {
    /// The file, or `standard input`.
    pub what: String,
    /// Why.
    pub reason: String,
}

/// Reads `path` (`-`: standard input) as UTF-8 text of at most [`MAX_DOCUMENT_BYTES`].
pub fn read_document(path: &Path) -> Result<String, ReadError> {
    if path.as_os_str() == "-" {
        read_limited(std::io::stdin().lock(), "standard input")
    } else {
        let what = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| ReadError {
            what: what.clone(),
            reason: e.to_string(),
        })?;
        read_limited(file, &what)
    }
}

/// Reads `from` as UTF-8 text of at most [`MAX_DOCUMENT_BYTES`]; `what` names it in errors.
pub fn read_limited(from: impl Read, what: &str) -> Result<String, ReadError> {
    let err = |reason: String| ReadError {
        what: what.to_string(),
        reason,
    };
    let mut bytes = Vec::new();
    from.take(MAX_DOCUMENT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| err(e.to_string()))?;
    if bytes.len() as u64 > MAX_DOCUMENT_BYTES {
        return Err(err(format!(
            "larger than {} MiB, the limit of an input document",
            MAX_DOCUMENT_BYTES >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        err(format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })
}
