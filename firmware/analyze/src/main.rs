//! `quadcable-fw-analyze LIB --modules a,b`: code size and worst-case stack of the generated
//! functions in a static library cross-built for a Thumb target (`cargo xtask firmware` runs it).
//!
//! Code size is the ELF symbol size. The own frame of a function comes from decoding its Thumb
//! code (see [`thumb`]); where the compiler also emitted a `.stack_sizes` section
//! (`-Z emit-stack-sizes`), both must agree. The worst case adds the deepest chain of callees,
//! found from the call relocations (`R_ARM_THM_CALL`, `R_ARM_THM_JUMP24`, `R_ARM_THM_JUMP19`) of the
//! archive's objects, `core` and `compiler_builtins` (the soft-float routines) included.

mod panics;
mod thumb;

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::process::ExitCode;

use object::read::archive::ArchiveFile;
use object::{Object, ObjectSection, ObjectSymbol, RelocationTarget, SectionIndex, SymbolKind};

/// A function: (archive member, section, offset of its first instruction).
type FuncKey = (usize, usize, u64);

/// The callee of a call relocation.
#[derive(Clone, Debug)]
enum Callee {
    /// A function of the archive.
    Known(FuncKey),
    /// A symbol no object of the archive defines.
    External(String),
}

/// One function of the archive.
#[derive(Clone, Debug)]
struct Func {
    /// Symbol names (aliases share a key).
    names: Vec<String>,
    /// Demangled name without the hash.
    display: String,
    /// Whether a global symbol names it.
    global: bool,
    /// Code size in bytes.
    size: u64,
    /// Stack use decoded from the code.
    stack: thumb::StackUse,
    /// The compiler's `.stack_sizes` entry, when there is one.
    llvm: Option<u64>,
    /// Called functions.
    calls: Vec<Callee>,
}

/// Worst-case stack of a function including its callees.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Worst {
    /// Bytes, and the chain of callees that reaches it.
    Bytes(u64, Vec<FuncKey>),
    /// Not known, and why.
    Unknown(String),
}

type Error = Box<dyn std::error::Error>;

fn uleb128(data: &[u8], at: &mut usize) -> Option<u64> {
    let mut value = 0u64;
    for shift in (0..64).step_by(7) {
        let byte = *data.get(*at)?;
        *at += 1;
        value |= u64::from(byte & 0x7F) << shift;
        if byte & 0x80 == 0 {
            return Some(value);
        }
    }
    None
}

/// `<a::B>::f` (v0 mangling of an inherent method) as `a::B::f`, the legacy form.
fn normalize(display: &str) -> String {
    if let Some(rest) = display.strip_prefix('<') {
        if let Some(close) = rest.find(">::") {
            let inner = &rest[..close];
            if !inner.contains(" as ") && !inner.contains('<') {
                return format!("{inner}{}", &rest[close + 1..]);
            }
        }
    }
    display.to_string()
}

struct Archive {
    funcs: BTreeMap<FuncKey, Func>,
}

/// Reads every ELF object of the archive.
fn load(data: &[u8]) -> Result<Archive, Error> {
    let archive = ArchiveFile::parse(data)?;
    let mut funcs: BTreeMap<FuncKey, Func> = BTreeMap::new();
    let mut globals = HashMap::new();
    let mut pending: Vec<(FuncKey, String)> = Vec::new();
    for (mi, member) in archive.members().enumerate() {
        let member = member?;
        let name = String::from_utf8_lossy(member.name()).to_string();
        if !name.ends_with(".o") {
            continue;
        }
        let bytes = member.data(data)?;
        let file = match object::File::parse(bytes) {
            Ok(f) => f,
            Err(_) => continue,
        };
        if file.architecture() != object::Architecture::Arm {
            return Err(format!(
                "{name}: {:?} code; the analysis reads Thumb (ARM) objects",
                file.architecture()
            )
            .into());
        }
        // Mapping symbols ($t code, $d data) and functions, per section.
        let mut maps: HashMap<usize, Vec<(u64, bool)>> = HashMap::new();
        let mut by_section: HashMap<usize, Vec<FuncKey>> = HashMap::new();
        for sym in file.symbols() {
            let Some(SectionIndex(sec)) = sym.section_index() else {
                continue;
            };
            let sname = sym.name().unwrap_or("");
            if sname == "$t" || sname.starts_with("$t.") {
                maps.entry(sec).or_default().push((sym.address(), true));
                continue;
            }
            if sname == "$d"
                || sname.starts_with("$d.")
                || sname == "$a"
                || sname.starts_with("$a.")
            {
                maps.entry(sec).or_default().push((sym.address(), false));
                continue;
            }
            if sym.kind() != SymbolKind::Text || !sym.is_definition() || sym.size() == 0 {
                continue;
            }
            let key = (mi, sec, sym.address() & !1);
            let display = normalize(&format!("{:#}", rustc_demangle::demangle(sname)));
            let entry = funcs.entry(key).or_insert_with(|| Func {
                names: Vec::new(),
                display: display.clone(),
                global: false,
                size: sym.size(),
                stack: thumb::StackUse::default(),
                llvm: None,
                calls: Vec::new(),
            });
            entry.names.push(sname.to_string());
            if sym.is_global() {
                entry.global = true;
                // Prefer the readable alias for display.
                if !sname.starts_with("_ZN") {
                    entry.display = display;
                }
                globals.entry(sname.to_string()).or_insert(key);
            }
            let list = by_section.entry(sec).or_default();
            if !list.contains(&key) {
                list.push(key);
            }
        }
        // Decode every function.
        for (&sec, keys) in &by_section {
            let section = file.section_by_index(SectionIndex(sec))?;
            let code = section.data()?;
            let mut marks = maps.get(&sec).cloned().unwrap_or_default();
            marks.sort();
            for key in keys {
                let Some(f) = funcs.get_mut(key) else {
                    continue;
                };
                let start = key.2 as usize;
                let end = start + f.size as usize;
                let Some(bytes) = code.get(start..end) else {
                    f.stack.unknown = Some("symbol outside its section".into());
                    continue;
                };
                let ranges = code_ranges(&marks, start as u64, end as u64);
                f.stack = thumb::stack_use(bytes, &ranges);
            }
        }
        // Call relocations and the compiler's stack sizes.
        for section in file.sections() {
            let sec = section.index().0;
            let sname = section.name().unwrap_or("");
            if sname == ".stack_sizes" {
                let data = section.data()?;
                let relocs: HashMap<u64, object::Relocation> = section.relocations().collect();
                let mut at = 0usize;
                while at + 4 <= data.len() {
                    let addend =
                        u32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]]);
                    let reloc = relocs.get(&(at as u64));
                    at += 4;
                    let Some(size) = uleb128(data, &mut at) else {
                        break;
                    };
                    let Some(RelocationTarget::Symbol(si)) = reloc.map(|r| r.target()) else {
                        continue;
                    };
                    let sym = file.symbol_by_index(si)?;
                    let Some(SectionIndex(tsec)) = sym.section_index() else {
                        continue;
                    };
                    let addr = (sym.address() + u64::from(addend)) & !1;
                    if let Some(f) = funcs.get_mut(&(mi, tsec, addr)) {
                        f.llvm = Some(size);
                    }
                }
                continue;
            }
            let Some(keys) = by_section.get(&sec) else {
                continue;
            };
            for (offset, reloc) in section.relocations() {
                let object::RelocationFlags::Elf { r_type } = reloc.flags() else {
                    continue;
                };
                // R_ARM_THM_CALL (bl), R_ARM_THM_JUMP24 (b.w), R_ARM_THM_JUMP19 (b<c>.w)
                if !matches!(r_type.0, 10 | 30 | 51) {
                    continue;
                }
                let Some(&caller) = keys.iter().find(|k| {
                    funcs
                        .get(k)
                        .is_some_and(|f| k.2 <= offset && offset < k.2 + f.size)
                }) else {
                    continue;
                };
                let RelocationTarget::Symbol(si) = reloc.target() else {
                    continue;
                };
                let sym = file.symbol_by_index(si)?;
                let tname = sym.name().unwrap_or("").to_string();
                let callee = match sym.section_index() {
                    Some(SectionIndex(tsec)) if sym.kind() == SymbolKind::Text => {
                        Callee::Known((mi, tsec, sym.address() & !1))
                    }
                    Some(SectionIndex(tsec)) if sym.kind() == SymbolKind::Section => {
                        // A branch to a section symbol: the target is the function that starts the
                        // section (the only form LLVM emits for local targets).
                        match by_section.get(&tsec).and_then(|k| k.iter().min()) {
                            Some(&k) => Callee::Known(k),
                            None => Callee::External(format!("{tname} (section)")),
                        }
                    }
                    _ => {
                        pending.push((caller, tname.clone()));
                        continue;
                    }
                };
                if let Some(f) = funcs.get_mut(&caller) {
                    f.calls.push(callee);
                }
            }
        }
    }
    // Resolve calls to symbols of other objects.
    for (caller, name) in pending {
        let callee = match globals.get(&name) {
            Some(&k) => Callee::Known(k),
            None => Callee::External(name),
        };
        if let Some(f) = funcs.get_mut(&caller) {
            f.calls.push(callee);
        }
    }
    Ok(Archive { funcs })
}

/// The code ranges (offsets relative to the function) between `$t` and `$d` mapping symbols.
fn code_ranges(marks: &[(u64, bool)], start: u64, end: u64) -> Vec<(usize, usize)> {
    let mut state = marks
        .iter()
        .rfind(|(a, _)| *a <= start)
        .map(|(_, code)| *code)
        .unwrap_or(true);
    let mut ranges = Vec::new();
    let mut from = start;
    for &(addr, code) in marks.iter().filter(|(a, _)| *a > start && *a < end) {
        if state && !code {
            ranges.push(((from - start) as usize, (addr - start) as usize));
        } else if !state && code {
            from = addr;
        }
        state = code;
    }
    if state {
        ranges.push(((from - start) as usize, (end - start) as usize));
    }
    ranges
}

/// Worst-case stack of `key` including its callees (memoized depth-first search).
fn worst(
    a: &Archive,
    key: FuncKey,
    memo: &mut HashMap<FuncKey, Worst>,
    path: &mut Vec<FuncKey>,
) -> Worst {
    if let Some(w) = memo.get(&key) {
        return w.clone();
    }
    let Some(f) = a.funcs.get(&key) else {
        return Worst::Unknown("not in the archive".into());
    };
    if path.contains(&key) {
        return Worst::Unknown(format!("recursion through {}", f.display));
    }
    let result = if let Some(why) = &f.stack.unknown {
        Worst::Unknown(format!("{}: {why}", f.display))
    } else if !f.stack.indirect.is_empty() {
        Worst::Unknown(format!(
            "{}: indirect call or branch at +{:#x}",
            f.display, f.stack.indirect[0]
        ))
    } else {
        path.push(key);
        let mut deepest: (u64, Vec<FuncKey>) = (0, Vec::new());
        let mut unknown = None;
        for c in &f.calls {
            match c {
                Callee::Known(k) => match worst(a, *k, memo, path) {
                    Worst::Bytes(b, chain) => {
                        if b > deepest.0 {
                            let mut ch = vec![*k];
                            ch.extend(chain);
                            deepest = (b, ch);
                        }
                    }
                    Worst::Unknown(why) => {
                        unknown.get_or_insert(why);
                    }
                },
                Callee::External(name) => {
                    unknown.get_or_insert(format!("calls {name}, defined outside the archive"));
                }
            }
        }
        path.pop();
        match unknown {
            Some(why) => Worst::Unknown(why),
            None => Worst::Bytes(u64::from(f.stack.frame) + deepest.0, deepest.1),
        }
    };
    memo.insert(key, result.clone());
    result
}

/// Every function reachable from `roots`, roots included.
fn reachable(a: &Archive, roots: &[FuncKey]) -> Vec<FuncKey> {
    let mut seen: Vec<FuncKey> = Vec::new();
    let mut stack: Vec<FuncKey> = roots.to_vec();
    while let Some(k) = stack.pop() {
        if seen.contains(&k) {
            continue;
        }
        seen.push(k);
        if let Some(f) = a.funcs.get(&k) {
            for c in &f.calls {
                if let Callee::Known(c) = c {
                    stack.push(*c);
                }
            }
        }
    }
    seen
}

/// Short name for the report: the path below `quadcable_generated::<module>::`.
fn short(display: &str, module: &str) -> String {
    let prefix = format!("quadcable_generated::{module}::");
    display
        .strip_prefix(&prefix)
        .map(str::to_string)
        .unwrap_or_else(|| {
            display
                .strip_prefix("quadcable_capi::")
                .unwrap_or(display)
                .to_string()
        })
}

/// The report's order: `Model::new`, `Model::from_valid`, then the functions in the order of
/// `--functions` (a method `Model::<f>` or `<f>_...`, a C wrapper `..._<f>`), then the rest.
fn order(name: &str, functions: &[String]) -> usize {
    if name.ends_with("Model::new") {
        return 0;
    }
    if name.ends_with("Model::from_valid") {
        return 1;
    }
    // The longest name that matches, so that `step_jacobian` is not `step`.
    let mut best: Option<(usize, usize)> = None;
    for (k, f) in functions.iter().enumerate() {
        let method = format!("Model::{f}");
        let wrapper = format!("_{f}");
        let hit = name.contains(&format!("{method}_"))
            || name.ends_with(&method)
            || name.ends_with(&wrapper);
        if hit && best.is_none_or(|(_, len)| f.len() > len) {
            best = Some((k, f.len()));
        }
    }
    best.map_or(usize::MAX, |(k, _)| 2 + k)
}

struct Args {
    lib: String,
    modules: Vec<String>,
    functions: Vec<String>,
    title: String,
    panic_paths: bool,
}

fn parse_args() -> Result<Args, Error> {
    let mut it = std::env::args().skip(1);
    let mut lib = None;
    let mut modules = Vec::new();
    let mut functions = Vec::new();
    let mut title = String::from("static library");
    let mut panic_paths = false;
    while let Some(a) = it.next() {
        match a.as_str() {
            "--panic-paths" => panic_paths = true,
            "--modules" => {
                let v = it.next().ok_or("--modules needs a comma-separated list")?;
                modules = v.split(',').map(str::to_string).collect();
            }
            "--functions" => {
                let v = it
                    .next()
                    .ok_or("--functions needs a comma-separated list")?;
                functions = v.split(',').map(str::to_string).collect();
            }
            "--title" => title = it.next().ok_or("--title needs a value")?,
            "-h" | "--help" => {
                return Err(
                    "usage: quadcable-fw-analyze LIB.a --modules links1,links5_f32 \
                     --functions forward_dynamics,jacobians,... [--title TEXT]"
                        .into(),
                )
            }
            _ if lib.is_none() && !a.starts_with('-') => lib = Some(a),
            _ => return Err(format!("unexpected argument {a:?}").into()),
        }
    }
    let lib = lib.ok_or("give the static library to analyze")?;
    if (modules.is_empty() || functions.is_empty()) && !panic_paths {
        return Err("give --modules and --functions".into());
    }
    Ok(Args {
        lib,
        modules,
        functions,
        title,
        panic_paths,
    })
}

fn fmt_worst(w: &Worst) -> String {
    match w {
        Worst::Bytes(b, _) => b.to_string(),
        Worst::Unknown(_) => "unknown".into(),
    }
}

fn run() -> Result<bool, Error> {
    let args = parse_args()?;
    let data = std::fs::read(&args.lib).map_err(|e| format!("cannot read {}: {e}", args.lib))?;
    if args.panic_paths {
        let found = panics::panic_paths(&data)?;
        if found.is_empty() {
            println!("no function of the quadcable crates or libm calls a panic function");
        }
        for line in &found {
            println!("{line}");
        }
        return Ok(found.is_empty());
    }
    let a = load(&data)?;
    let mut memo = HashMap::new();
    let mut ok = true;
    let mut report = String::new();
    let mut summary = String::new();
    let checked = a.funcs.values().filter(|f| f.llvm.is_some()).count();
    let _ = writeln!(
        report,
        "Code size and stack per generated function: {}\n\
         code = ELF symbol size; frame = own stack frame, decoded from the Thumb code; worst = frame\n\
         plus the deepest chain of callees (soft-float, libm and memcpy routines included); bytes.",
        args.title
    );
    if checked > 0 {
        let _ = writeln!(
            report,
            "The decoded frames were checked against the compiler's .stack_sizes entries of {checked} \
             function(s)."
        );
    }
    let _ = writeln!(
        summary,
        "| module | Rust API code (B) | C ABI wrappers (B) | code incl. helpers (B) | worst stack, Rust API (B) | worst stack, C ABI (B) |\n\
         | --- | ---: | ---: | ---: | --- | --- |"
    );
    // The compiler's numbers, where present, must match the decoded ones.
    for f in a.funcs.values() {
        if let (Some(llvm), None) = (f.llvm, &f.stack.unknown) {
            if llvm != u64::from(f.stack.frame) {
                ok = false;
                let _ = writeln!(
                    report,
                    "MISMATCH {}: decoded frame {} B, .stack_sizes {llvm} B",
                    f.display, f.stack.frame
                );
            }
        }
    }
    for module in &args.modules {
        let rust_prefix = format!("quadcable_generated::{module}::");
        let capi_prefix = format!("quadcable_capi::{module}_capi::");
        let exported: Vec<String> = args
            .functions
            .iter()
            .map(|f| format!("quadcable_{module}_{f}"))
            .collect();
        let mut rust: Vec<FuncKey> = Vec::new();
        let mut c: Vec<FuncKey> = Vec::new();
        for (k, f) in &a.funcs {
            if f.display.starts_with(&rust_prefix) {
                rust.push(*k);
            } else if f.display.starts_with(&capi_prefix)
                || (f.global && f.names.iter().any(|n| exported.contains(n)))
            {
                c.push(*k);
            }
        }
        if rust.is_empty() {
            return Err(format!(
                "no function of quadcable_generated::{module} in {}",
                args.lib
            )
            .into());
        }
        let sort = |v: &mut Vec<FuncKey>| {
            v.sort_by_key(|k| {
                let s = short(&a.funcs[k].display, module);
                (order(&s, &args.functions), s)
            })
        };
        sort(&mut rust);
        sort(&mut c);
        let _ = writeln!(
            report,
            "\n{module:<52} {:>8} {:>8} {:>8}  deepest callee",
            "code", "frame", "worst"
        );
        // Per group (Rust API, C ABI): the deepest function, or the first unknown one.
        let mut worst_fn: [(u64, String); 2] = Default::default();
        let mut unknown_fn: [Option<String>; 2] = [None, None];
        for (gi, (group, keys)) in [("", &rust), (" [C]", &c)].into_iter().enumerate() {
            for k in keys.iter() {
                let f = &a.funcs[k];
                let w = worst(&a, *k, &mut memo, &mut Vec::new());
                let name = format!("{}{group}", short(&f.display, module));
                let callee = match &w {
                    Worst::Bytes(_, chain) => chain
                        .first()
                        .map(|c| a.funcs[c].display.clone())
                        .unwrap_or_default(),
                    Worst::Unknown(why) => why.clone(),
                };
                let _ = writeln!(
                    report,
                    "  {name:<50} {:>8} {:>8} {:>8}  {callee}",
                    f.size,
                    if f.stack.unknown.is_some() {
                        "?".to_string()
                    } else {
                        f.stack.frame.to_string()
                    },
                    fmt_worst(&w)
                );
                match w {
                    Worst::Bytes(b, _) if b > worst_fn[gi].0 => {
                        worst_fn[gi] = (b, short(&f.display, module))
                    }
                    Worst::Bytes(..) => {}
                    Worst::Unknown(_) => {
                        unknown_fn[gi].get_or_insert(name.clone());
                    }
                }
            }
        }
        let code_rust: u64 = rust.iter().map(|k| a.funcs[k].size).sum();
        let code_c: u64 = c.iter().map(|k| a.funcs[k].size).sum();
        let roots: Vec<FuncKey> = rust.iter().chain(c.iter()).copied().collect();
        let all = reachable(&a, &roots);
        let helpers: Vec<&Func> = all
            .iter()
            .filter(|k| !roots.contains(k))
            .map(|k| &a.funcs[k])
            .collect();
        let code_all: u64 = code_rust + code_c + helpers.iter().map(|f| f.size).sum::<u64>();
        let mut helper_names: Vec<String> = helpers
            .iter()
            .map(|f| format!("{} {}", f.display, f.size))
            .collect();
        helper_names.sort();
        let _ = writeln!(
            report,
            "  total: Rust API {code_rust} B, C ABI wrappers {code_c} B, with the {} helper \
             function(s) they call {code_all} B\n  helpers: {}",
            helpers.len(),
            if helper_names.is_empty() {
                "none".to_string()
            } else {
                helper_names.join(", ")
            }
        );
        let mut worst_text = [String::new(), String::new()];
        for gi in 0..2 {
            worst_text[gi] = match &unknown_fn[gi] {
                Some(name) => {
                    ok = false;
                    format!("unknown ({name})")
                }
                None => format!("{} (`{}`)", worst_fn[gi].0, worst_fn[gi].1),
            };
        }
        let _ = writeln!(
            summary,
            "| `{module}` | {code_rust} | {code_c} | {code_all} | {} | {} |",
            worst_text[0], worst_text[1]
        );
    }
    println!("{report}\nSummary (markdown):\n\n{summary}");
    Ok(ok)
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("error: the analysis found problems (see above)");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uleb128_reads_multibyte_values() {
        let mut at = 0;
        assert_eq!(uleb128(&[0xB0, 0x02], &mut at), Some(304));
        assert_eq!(at, 2);
        let mut at = 0;
        assert_eq!(uleb128(&[0x80], &mut at), None);
    }

    #[test]
    fn code_ranges_follow_mapping_symbols() {
        // $t at 0, $d at 8, $t at 12, function [0, 16)
        let marks = [(0, true), (8, false), (12, true)];
        assert_eq!(code_ranges(&marks, 0, 16), vec![(0, 8), (12, 16)]);
        // No marks: all code.
        assert_eq!(code_ranges(&[], 4, 10), vec![(0, 6)]);
    }

    #[test]
    fn v0_inherent_paths_are_normalized() {
        assert_eq!(normalize("<a::b::Model>::new"), "a::b::Model::new");
        assert_eq!(
            normalize("<u32 as core::fmt::Debug>::fmt"),
            "<u32 as core::fmt::Debug>::fmt"
        );
        assert_eq!(normalize("a::b::f"), "a::b::f");
    }
}
