//! The tests of `case::document` (`verify/src/case/document.rs`), through its public API.

use quadcable_verify::case::document::*;
use std::io::Read;
use std::path::Path;

#[test]
fn documents_are_bounded_utf8() {
    assert_eq!(read_limited(&b"{}"[..], "x"), Ok("{}".to_string()));
    let e = read_limited(&b"{\"a\": \xff}"[..], "bad.json").unwrap_err();
    assert_eq!(
        e.to_string(),
        "cannot read bad.json: not UTF-8 text (invalid byte at offset 6)"
    );
    let big = std::io::repeat(b' ').take(MAX_DOCUMENT_BYTES + 10);
    let e = read_limited(big, "big.json").unwrap_err();
    assert!(e.reason.contains("64 MiB"), "{e}");
    let e = read_document(Path::new("/nonexistent/file.json")).unwrap_err();
    assert!(e
        .to_string()
        .starts_with("cannot read /nonexistent/file.json: "));
}
