//! Which functions of the project's crates still call a panic function: the diagnosis printed
//! when the no-panic link proof fails. Works on any ELF archive (host or Thumb).

use std::collections::{BTreeSet, HashMap};

use object::read::archive::ArchiveFile;
use object::{Object, ObjectSection, ObjectSymbol, RelocationTarget, SectionIndex, SymbolKind};

/// Crates whose objects are searched, by archive member name (`libm` is left out: several of its
/// functions that the generated code never calls keep panic paths).
const OURS: &[&str] = &["quadcable_generated-", "quadcable_capi-", "quadcable-"];

/// Whether a (demangled) symbol is one of core's panic entry points.
pub fn is_panic(name: &str) -> bool {
    name.starts_with("core::panicking::")
        || name.contains("unwrap_failed")
        || name.contains("expect_failed")
        || (name.starts_with("core::slice::index::") && name.contains("fail"))
        || name.starts_with("core::str::slice_error_fail")
        || name == "rust_begin_unwind"
}

/// (member, section, start)
type Key = (usize, usize, u64);

/// One line per function of the project's crates that references a panic function directly,
/// with the chain of its callers up to a function of the project.
pub fn panic_paths(data: &[u8]) -> Result<Vec<String>, Box<dyn std::error::Error>> {
    let archive = ArchiveFile::parse(data)?;
    let mut files = Vec::new();
    for (mi, member) in archive.members().enumerate() {
        let member = member?;
        let mname = String::from_utf8_lossy(member.name()).to_string();
        if !mname.ends_with(".o") || !OURS.iter().any(|c| mname.starts_with(c)) {
            continue;
        }
        if let Ok(file) = object::File::parse(member.data(data)?) {
            let krate = mname.split('-').next().unwrap_or("").to_string();
            files.push((mi, krate, file));
        }
    }
    // Every function, and the global names across the objects (codegen units call each other).
    let mut funcs: HashMap<Key, (String, u64, String)> = HashMap::new();
    let mut by_name: HashMap<String, Key> = HashMap::new();
    for (mi, krate, file) in &files {
        for sym in file.symbols() {
            if sym.kind() != SymbolKind::Text || !sym.is_definition() {
                continue;
            }
            if let Some(SectionIndex(sec)) = sym.section_index() {
                let raw = sym.name().unwrap_or("");
                let key = (*mi, sec, sym.address() & !1);
                let name = format!("{:#}", rustc_demangle::demangle(raw));
                funcs.insert(key, (name, sym.size(), krate.clone()));
                by_name.insert(raw.to_string(), key);
            }
        }
    }
    let containing = |mi: usize, sec: usize, offset: u64| {
        funcs
            .iter()
            .find(|((m, s, a), (_, size, _))| {
                *m == mi && *s == sec && *a <= offset && offset < a + (*size).max(1)
            })
            .map(|(k, _)| *k)
    };
    let mut callers: HashMap<Key, BTreeSet<Key>> = HashMap::new();
    let mut panicking: Vec<(Key, String)> = Vec::new();
    for (mi, _, file) in &files {
        for section in file.sections() {
            let sec = section.index().0;
            for (offset, reloc) in section.relocations() {
                let RelocationTarget::Symbol(si) = reloc.target() else {
                    continue;
                };
                let Ok(sym) = file.symbol_by_index(si) else {
                    continue;
                };
                let Some(caller) = containing(*mi, sec, offset) else {
                    continue;
                };
                let raw = sym.name().unwrap_or("");
                let target = format!("{:#}", rustc_demangle::demangle(raw));
                if is_panic(&target) {
                    panicking.push((caller, target));
                    continue;
                }
                let callee = match sym.section_index() {
                    Some(SectionIndex(tsec)) => containing(*mi, tsec, sym.address() & !1),
                    None => by_name.get(raw).copied(),
                };
                if let Some(callee) = callee {
                    callers.entry(callee).or_default().insert(caller);
                }
            }
        }
    }
    let mut lines = Vec::new();
    for (f, target) in panicking {
        let named = |k: &Key| funcs[k].0.starts_with("quadcable");
        let mut chain = vec![funcs[&f].0.clone()];
        let mut at = f;
        for _ in 0..8 {
            if named(&at) {
                break;
            }
            let Some(up) = callers
                .get(&at)
                .and_then(|c| c.iter().find(|k| named(k)).or(c.iter().next()))
            else {
                break;
            };
            at = *up;
            chain.push(funcs[&at].0.clone());
        }
        chain.reverse();
        lines.push(format!(
            "{}: {} calls {target}",
            funcs[&f].2,
            chain.join(" -> ")
        ));
    }
    lines.sort();
    lines.dedup();
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panic_entry_points_are_recognized() {
        assert!(is_panic("core::panicking::panic_bounds_check"));
        assert!(is_panic("core::option::unwrap_failed"));
        assert!(is_panic("core::slice::index::slice_end_index_len_fail"));
        assert!(!is_panic("core::ptr::drop_in_place<u8>"));
    }
}
