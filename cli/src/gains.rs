//! `quadcable gains` (and `cargo xtask gains`): the linearized model of Proposition 2, PBH
//! controllability, closed-loop spectra of the printed and the adopted link-feedback forms, the
//! full linearization with the attitude loop, and LQR gains (`docs/paper-notes.md,
//! "Controller"`). The analysis is `quadcable_verify::gains`; this module reads the files and
//! renders the tables and the JSON.

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::{json, Map, Value};

use quadcable_verify::case::{malformed_json, parse_cases, read_document, ParamsJson};
use quadcable_verify::gains::{FormSpectrum, GainsAnalysis, GainsError};
use quadcable_verify::linear::{
    gains_from_json, AttitudeGains, Controllability, Gains, LinkFeedback, Mode, Spectrum, MAX_LINKS,
};
use quadcable_verify::lqr::Weights;
use quadcable_verify::Params;

/// The paper's example, shipped with the project (params, printed gains, example LQR weights).
pub const PAPER_EXAMPLE_N5: &str = include_str!("../../data/paper-example-n5.json");

const AFTER_HELP: &str = "\
--params FILE: a case-JSON file holding one case, a params object, or an object with a \"params\"
member (data/paper-example-n5.json is one). Default: the paper's example (m = 0.5,
J = diag(0.557, 0.557, 1.05)e-2, g = 9.81) with N links of m_i = 0.1, l_i = 0.1.

--gains FILE: {\"k_x\", \"k_v\", \"k_q\": [N], \"k_omega\": [N]} with optional \"k_R_over_eps2\",
\"k_Omega_over_eps\" (both or neither: they add the full linearization with the attitude loop),
at the top level or under \"gains\". Default for N = 5: the paper's printed gains
(data/paper-example-n5.json).

--lqr FILE: weights on the state [dx, C^T xi_1..N, dx_dot, C^T xi_dot_1..N] and the force du,
at the top level or under \"lqr\": {\"Q_diag\": [6+4N], \"R_diag\": [3]}, or the scalar form
{\"q_x\", \"q_v\", \"q_q\": number | [N], \"q_omega\": number | [N], \"r\": number | [3]}.

Link-feedback forms (d_i = C^T (q_i - e3), the link's horizontal displacement):
  as_printed           du = -k_q I_3x2 C^T(e3 x q_i) - k_w I_3x2 C^T domega_i   (eq. (delu))
  as_printed_negated   the same with the opposite sign
  displacement_oppose  du = -k_q d_i - k_w d_i_dot
  displacement_follow  du = +k_q d_i + k_w d_i_dot   (adopted)
each with du = -k_x dx - k_v dx_dot + ..., du = u + M00 g e3 (e3 down).

FILE may be - (standard input) for one of --params, --gains, --lqr. In --json, a mode's
\"time_constant\" is null when the mode does not decay (Re = 0: an infinite time constant; the
table shows -) and a spectrum's \"min_damping_ratio\" is null when it has no complex pair;
every other number is finite.";

/// Arguments of `quadcable gains`.
#[derive(clap::Args, Debug)]
#[command(after_long_help = AFTER_HELP)]
pub struct GainsArgs {
    /// Number of links N (1..=64).
    #[arg(long, value_name = "N")]
    pub links: usize,
    /// Parameters: a case-JSON case, a params object, or an object with a "params" member.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Controller gains (default for N = 5: the paper's printed gains).
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// LQR weights; prints the LQR gain and its closed-loop spectrum.
    #[arg(long, value_name = "FILE")]
    pub lqr: Option<PathBuf>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

type Error = Box<dyn std::error::Error>;

/// What the command prints for `args`, or the error.
pub fn output(args: &GainsArgs) -> Result<String, Error> {
    let report = analyse(args)?;
    Ok(if args.json {
        format!("{}\n", serde_json::to_string_pretty(&report_json(&report))?)
    } else {
        render_text(&report)
    })
}

/// Runs the command.
pub fn run(args: GainsArgs) -> Result<(), Error> {
    print!("{}", output(&args)?);
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Input
// ---------------------------------------------------------------------------------------------

/// Reads a file of `--params`, `--gains` or `--lqr` (`-`: standard input), naming the flag.
fn read_file(flag: &str, path: &Path) -> Result<String, Error> {
    read_document(path).map_err(|e| format!("{flag}: {e}").into())
}

/// The name of an input file in the report (`params_source`, ...).
fn report_source(path: &Path) -> String {
    if path.as_os_str() == "-" {
        "standard input".into()
    } else {
        path.display().to_string()
    }
}

/// The name of an input in messages: the flag and the file.
fn source_of(flag: &str, path: &Path) -> String {
    if path.as_os_str() == "-" {
        format!("{flag} (standard input)")
    } else {
        format!("{flag} {}", path.display())
    }
}

fn parse_json(text: &str, source: &str) -> Result<Value, Error> {
    serde_json::from_str(text).map_err(|e| {
        let (at, reason) = malformed_json(text, &e);
        format!("{source}: (document) = {at}: {reason}").into()
    })
}

/// Reads parameters from case-JSON text: one case (also a one-element array), a params object,
/// or an object with a `params` member. Parsing and validation are `case::parse_cases`'s: a bare
/// params object is wrapped into a case at the hanging equilibrium.
pub fn params_from_text(text: &str, source: &str) -> Result<Params, Error> {
    let value = parse_json(text, source)?;
    let fail = |e: quadcable_verify::case::CaseError| -> Error {
        format!("{source}: {} = {}: {}", e.field, e.value, e.reason).into()
    };
    let obj = match &value {
        Value::Object(o) => o,
        Value::Array(items) => {
            if items.len() != 1 {
                return Err(format!(
                    "{source}: an array of {} cases; the gain analysis takes one case or a params object",
                    items.len()
                )
                .into());
            }
            let cases = parse_cases(text).map_err(fail)?;
            return Ok(cases[0].params.clone());
        }
        other => {
            return Err(format!(
                "{source}: (document) = {}: expected a case or a params object",
                quadcable_verify::case::value_text(other)
            )
            .into())
        }
    };
    if obj.contains_key("state") || obj.contains_key("input") {
        let cases = parse_cases(text).map_err(fail)?;
        return Ok(cases[0].params.clone());
    }
    let params = obj.get("params").cloned().unwrap_or_else(|| value.clone());
    let n = params
        .get("mi")
        .and_then(Value::as_array)
        .map_or(1, Vec::len);
    let case = json!({
        "params": params,
        "state": {
            "x": [0.0, 0.0, 0.0],
            "v": [0.0, 0.0, 0.0],
            "R": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            "Omega": [0.0, 0.0, 0.0],
            "q": vec![[0.0, 0.0, 1.0]; n],
            "omega": vec![[0.0, 0.0, 0.0]; n],
        },
        "input": { "f": 0.0, "M": [0.0, 0.0, 0.0] },
    });
    let cases = parse_cases(&case.to_string()).map_err(fail)?;
    Ok(cases[0].params.clone())
}

fn check_links(n: usize) -> Result<(), Error> {
    if n == 0 || n > MAX_LINKS {
        return Err(
            format!("--links = {n}: the number of links must be in 1..={MAX_LINKS}").into(),
        );
    }
    Ok(())
}

/// Gains from the JSON `text` read from `source`, for `n` links.
pub fn gains_from_text(
    text: &str,
    source: &str,
    n: usize,
) -> Result<(Gains, Option<AttitudeGains>), Error> {
    let value = parse_json(text, source)?;
    gains_from_json(&value, n).map_err(|e| format!("{source}: {e}").into())
}

/// LQR weights from the JSON `text` read from `source`, for `n` links.
pub fn weights_from_text(text: &str, source: &str, n: usize) -> Result<Weights, Error> {
    let value = parse_json(text, source)?;
    Weights::from_json(&value, n).map_err(|e| format!("{source}: {e}").into())
}

// ---------------------------------------------------------------------------------------------
// Analysis: the files, read in order, and the steps of `quadcable_verify::gains`
// ---------------------------------------------------------------------------------------------

/// The analysis and where its inputs came from.
#[derive(Clone, Debug)]
pub struct Report {
    /// The analysis of the gains.
    pub analysis: GainsAnalysis,
    /// Where the parameters came from (a file, standard input or the paper's).
    pub params_source: String,
    /// Where the gains came from, if given.
    pub gains_source: Option<String>,
    /// Where the LQR weights came from, if given.
    pub lqr_source: Option<String>,
}

/// The analysis `quadcable gains` reports for `args`, with where its inputs came from.
pub fn analyse(args: &GainsArgs) -> Result<Report, Error> {
    let n = args.links;
    check_links(n)?;
    let stdin: Vec<&str> = [
        ("--params", &args.params),
        ("--gains", &args.gains),
        ("--lqr", &args.lqr),
    ]
    .into_iter()
    .filter(|(_, p)| p.as_deref().is_some_and(|p| p.as_os_str() == "-"))
    .map(|(flag, _)| flag)
    .collect();
    if stdin.len() > 1 {
        return Err(format!(
            "{} = -: standard input can feed one of them only",
            stdin.join(" and ")
        )
        .into());
    }
    let params_label = args
        .params
        .as_deref()
        .map_or("the default parameters".to_string(), |p| {
            source_of("--params", p)
        });
    let (params, params_source) = match &args.params {
        Some(path) => {
            let text = read_file("--params", path)?;
            let params = params_from_text(&text, &source_of("--params", path))?;
            (params, report_source(path))
        }
        None => (
            quadcable_verify::linear::paper_params(n),
            format!("the paper's example with {n} links of m_i = 0.1, l_i = 0.1"),
        ),
    };
    if params.mi.len() != n {
        return Err(format!(
            "{params_label}: params.mi has {} entries but --links = {n}",
            params.mi.len()
        )
        .into());
    }
    let mut analysis = GainsAnalysis::new(params).map_err(|e| -> Error {
        match e {
            GainsError::Params(e) => format!("{params_label}: {e}").into(),
            GainsError::Numerical(e) => {
                format!("{params_label}: the analysis of these parameters failed: {e}").into()
            }
        }
    })?;

    let gains_input = match &args.gains {
        Some(path) => {
            let text = read_file("--gains", path)?;
            let gains = gains_from_text(&text, &source_of("--gains", path), n)?;
            Some((gains, report_source(path)))
        }
        None if n == 5 => Some((
            gains_from_text(PAPER_EXAMPLE_N5, "data/paper-example-n5.json", n)?,
            "data/paper-example-n5.json (the paper's printed gains)".to_string(),
        )),
        None => None,
    };
    let mut gains_source = None;
    if let Some(((gains, attitude), source)) = gains_input {
        analysis = analysis
            .with_gains(gains, attitude)
            .map_err(|e| format!("--gains {source}: the closed loop of these gains: {e}"))?;
        gains_source = Some(source);
    }

    let mut lqr_source = None;
    if let Some(path) = &args.lqr {
        let text = read_file("--lqr", path)?;
        let w = weights_from_text(&text, &source_of("--lqr", path), n)?;
        let source = report_source(path);
        analysis = analysis
            .with_lqr(&w)
            .map_err(|e| format!("LQR with weights from {source}: {e}"))?;
        lqr_source = Some(source);
    }

    Ok(Report {
        analysis,
        params_source,
        gains_source,
        lqr_source,
    })
}

// ---------------------------------------------------------------------------------------------
// Output
// ---------------------------------------------------------------------------------------------

fn params_json(p: &Params) -> ParamsJson {
    ParamsJson {
        m: p.m,
        j: [0, 1, 2].map(|r| [p.j[(r, 0)], p.j[(r, 1)], p.j[(r, 2)]]),
        g: p.g,
        mi: p.mi.clone(),
        li: p.li.clone(),
    }
}

fn to_value<T: Serialize>(x: &T) -> Value {
    serde_json::to_value(x).unwrap_or(Value::Null)
}

fn matrix_rows(m: &faer::Mat<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|r| Value::Array((0..m.ncols()).map(|c| json!(m[(r, c)])).collect()))
            .collect(),
    )
}

fn spectrum_json(s: &Spectrum) -> Value {
    let mut v = to_value(s);
    if let Value::Object(o) = &mut v {
        o.insert("stable".into(), json!(s.is_stable()));
        o.insert("min_damping_ratio".into(), json!(s.min_damping_ratio()));
    }
    v
}

fn form_description(form: LinkFeedback) -> &'static str {
    match form {
        LinkFeedback::AsPrinted => {
            "du = -k_q I_3x2 C^T(e3 x q_i) - k_w I_3x2 C^T domega_i (eq. (delu) as printed)"
        }
        LinkFeedback::AsPrintedNegated => "du = +k_q I_3x2 C^T(e3 x q_i) + k_w I_3x2 C^T domega_i",
        LinkFeedback::DisplacementOppose => "du = -k_q C^T(q_i - e3) - k_w C^T q_i_dot",
        LinkFeedback::DisplacementFollow => "du = +k_q C^T(q_i - e3) + k_w C^T q_i_dot (adopted)",
    }
}

/// The JSON report of `quadcable gains --json`.
pub fn report_json(r: &Report) -> Value {
    let a = &r.analysis;
    let mut out = Map::new();
    out.insert("links".into(), json!(a.links()));
    out.insert("state_dimension".into(), json!(6 + 4 * a.links()));
    out.insert("params_source".into(), json!(r.params_source));
    out.insert("params".into(), to_value(&params_json(&a.params)));
    out.insert("M00".into(), json!(a.model.m00));
    let mut ctrl = to_value(&a.controllability);
    if let Value::Object(o) = &mut ctrl {
        o.insert(
            "controllable".into(),
            json!(a.controllability.is_controllable()),
        );
    }
    out.insert("controllability".into(), ctrl);
    out.insert("open_loop".into(), spectrum_json(&a.open_loop));
    out.insert("adopted_form".into(), json!(LinkFeedback::ADOPTED.name()));
    if let Some(g) = &a.gains {
        let mut gains = to_value(&g.gains);
        if let (Value::Object(o), Some(a)) = (&mut gains, &g.attitude) {
            o.insert("k_R_over_eps2".into(), json!(a.k_r_over_eps2));
            o.insert("k_Omega_over_eps".into(), json!(a.k_omega_over_eps));
        }
        out.insert("gains_source".into(), json!(r.gains_source));
        out.insert("gains".into(), gains);
        let mut cl = Map::new();
        for f in &g.forms {
            let mut s = spectrum_json(&f.spectrum);
            if let Value::Object(o) = &mut s {
                o.insert("law".into(), json!(form_description(f.form)));
                o.insert("adopted".into(), json!(f.form == LinkFeedback::ADOPTED));
            }
            cl.insert(f.form.name().into(), s);
        }
        out.insert("closed_loop".into(), Value::Object(cl));
        if let Some(full) = &g.full {
            out.insert(
                "full_with_attitude".into(),
                json!({
                    "form": LinkFeedback::ADOPTED.name(),
                    "state": "[dx, C^T xi_i, dx_dot, C^T xi_dot_i, eta, Omega], R = I + hat(eta)",
                    "exact_feedforward": spectrum_json(&full.exact),
                    "no_feedforward": spectrum_json(&full.no_feedforward),
                }),
            );
        }
    }
    if let Some(l) = &a.lqr {
        out.insert(
            "lqr".into(),
            json!({
                "source": r.lqr_source,
                "Q_diag": l.q_diag,
                "R_diag": l.r_diag,
                "K": matrix_rows(&l.solution.k),
                "riccati_residual": l.solution.residual,
                "sign_iterations": l.solution.sign_iterations,
                "newton_steps": l.solution.newton_steps,
                "spectrum": spectrum_json(&l.solution.spectrum),
                "adopted_fit": to_value(&l.adopted_fit),
                "printed_fit": to_value(&l.printed_fit),
            }),
        );
    }
    Value::Object(out)
}

fn fmt_list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
    format!("[{}]", items.join(", "))
}

/// `[x; len]` when every entry is `x`, else the full list.
fn fmt_list_compact(v: &[f64]) -> String {
    match v.first() {
        Some(&x) if v.len() > 3 && v.iter().all(|&y| y == x) => format!("[{x}; {}]", v.len()),
        _ => fmt_list(v),
    }
}

fn fmt_g(x: f64) -> String {
    if x == 0.0 || (1e-3..1e4).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

/// A time constant: `-` for a mode that does not decay (`Re = 0`, an infinite time constant).
fn fmt_tau(x: f64) -> String {
    if x.is_finite() {
        fmt_g(x)
    } else {
        "-".into()
    }
}

fn fmt_mode(m: &Mode) -> String {
    let z = m.eigenvalue;
    let text = if m.complex_pair {
        format!("{:.4} ± {:.4}i", z.re, z.im)
    } else {
        format!("{:.4}", z.re)
    };
    format!("{text:<24}")
}

/// Groups equal modes (the horizontal axes give every planar mode twice) with multiplicities.
fn grouped(s: &Spectrum) -> Vec<(Mode, usize)> {
    let mut out: Vec<(Mode, usize)> = Vec::new();
    for m in &s.modes {
        let z = m.eigenvalue;
        match out.iter_mut().find(|(g, _)| {
            let w = g.eigenvalue;
            (w.re - z.re).hypot(w.im - z.im) <= 1e-7 * (1.0 + z.abs())
        }) {
            Some((_, k)) => *k += 1,
            None => out.push((*m, 1)),
        }
    }
    out
}

fn render_spectrum(out: &mut String, s: &Spectrum, indent: &str) {
    let verdict = if s.is_stable() { "stable" } else { "UNSTABLE" };
    let sl = s.slowest;
    out.push_str(&format!(
        "{indent}max Re = {} ({verdict}); slowest mode {} (time constant {} s, damping ratio {:.4})\n",
        fmt_g(s.max_real),
        fmt_mode(&sl).trim(),
        fmt_tau(sl.time_constant),
        sl.damping_ratio
    ));
    out.push_str(&format!(
        "{indent}{:<24}  {:>5}  {:>9}  {:>10}  {:>10}\n",
        "eigenvalue", "mult", "zeta", "|lambda|", "tau [s]"
    ));
    for (m, k) in grouped(s) {
        out.push_str(&format!(
            "{indent}{}  {:>5}  {:>9.4}  {:>10.4}  {:>10}\n",
            fmt_mode(&m),
            k,
            m.damping_ratio,
            m.natural_frequency,
            fmt_tau(m.time_constant)
        ));
    }
}

/// The text report of `quadcable gains`.
pub fn render_text(r: &Report) -> String {
    let a = &r.analysis;
    let mut out = String::new();
    let p = &a.params;
    out.push_str(&format!(
        "Linearized simplified model (Proposition 2): n = {} links, state [dx, C^T xi_i, dx_dot, C^T xi_dot_i], dimension {}\n",
        a.links(),
        6 + 4 * a.links()
    ));
    out.push_str(&format!("  parameters: {}\n", r.params_source));
    out.push_str(&format!(
        "  m = {}, J = diag({}, {}, {}), g = {}, M00 = {}\n  m_i = {}\n  l_i = {}\n",
        p.m,
        p.j[(0, 0)],
        p.j[(1, 1)],
        p.j[(2, 2)],
        p.g,
        a.model.m00,
        fmt_list_compact(&p.mi),
        fmt_list_compact(&p.li)
    ));
    match &a.controllability {
        Controllability::Controllable { weakest, tol } => out.push_str(&format!(
            "Controllability (PBH, rank [A - lambda I, B] by SVD, relative tolerance {tol:e}): controllable\n  weakest eigenvalue {} with sigma_min/sigma_max = {:.3e}\n",
            weakest.eigenvalue,
            weakest.margin()
        )),
        Controllability::Uncontrollable { eigenvalue, all, tol } => out.push_str(&format!(
            "Controllability (PBH, relative tolerance {tol:e}): NOT controllable at lambda = {eigenvalue} ({} deficient eigenvalue(s))\n",
            all.len()
        )),
    }
    out.push_str(&format!(
        "Open loop: max Re = {}, {} modes\n",
        fmt_g(a.open_loop.max_real),
        a.open_loop.modes.len()
    ));
    match &a.gains {
        None => out.push_str("\nNo gains given (--gains FILE; the paper's gains are the default for --links 5 only).\n"),
        Some(g) => {
            let source = r.gains_source.as_deref().unwrap_or_default();
            out.push_str(&format!("\nGains ({source}):\n"));
            out.push_str(&format!(
                "  k_x = {}, k_v = {}\n  k_q = {}\n  k_omega = {}\n",
                g.gains.k_x,
                g.gains.k_v,
                fmt_list(&g.gains.k_q),
                fmt_list(&g.gains.k_omega)
            ));
            if let Some(a) = &g.attitude {
                out.push_str(&format!(
                    "  k_R/eps^2 = {}, k_Omega/eps = {}\n",
                    a.k_r_over_eps2, a.k_omega_over_eps
                ));
            }
            let show = |out: &mut String, f: &FormSpectrum, title: &str| {
                out.push_str(&format!("\nClosed loop, {title}: {}\n", form_description(f.form)));
                render_spectrum(out, &f.spectrum, "  ");
            };
            for f in &g.forms {
                if f.form == LinkFeedback::AsPrinted {
                    show(&mut out, f, "link feedback as printed");
                }
            }
            for f in &g.forms {
                if f.form == LinkFeedback::ADOPTED {
                    show(&mut out, f, "adopted link feedback");
                }
            }
            out.push_str("\nOther candidate forms:\n");
            for f in &g.forms {
                if f.form != LinkFeedback::AsPrinted && f.form != LinkFeedback::ADOPTED {
                    out.push_str(&format!(
                        "  {:<20} max Re = {} ({}); {}\n",
                        f.form.name(),
                        fmt_g(f.spectrum.max_real),
                        if f.spectrum.is_stable() { "stable" } else { "UNSTABLE" },
                        form_description(f.form)
                    ));
                }
            }
            if let Some(full) = &g.full {
                let (exact, none) = (&full.exact, &full.no_feedforward);
                out.push_str(&format!(
                    "\nFull linearization with the attitude loop (adopted form; state adds eta, Omega; dimension {}):\n",
                    exact.eigenvalues.len()
                ));
                out.push_str("  exact Omega_c, Omega_c_dot feedforward in eq. (Mi):\n");
                render_spectrum(&mut out, exact, "    ");
                out.push_str("  without the feedforward (Omega_c = Omega_c_dot = 0):\n");
                out.push_str(&format!(
                    "    max Re = {} ({}); slowest mode {}\n",
                    fmt_g(none.max_real),
                    if none.is_stable() { "stable" } else { "UNSTABLE" },
                    fmt_mode(&none.slowest).trim()
                ));
            }
        }
    }
    if let Some(l) = &a.lqr {
        let s = &l.solution;
        let source = r.lqr_source.as_deref().unwrap_or_default();
        out.push_str(&format!("\nLQR (weights from {source}):\n"));
        out.push_str(&format!(
            "  Q_diag = {}\n  R_diag = {}\n",
            fmt_list_compact(&l.q_diag),
            fmt_list_compact(&l.r_diag)
        ));
        out.push_str(&format!(
            "  CARE: relative Riccati residual {:.2e} ({} sign iterations, {} Newton-Kleinman polishing steps)\n",
            s.residual, s.sign_iterations, s.newton_steps
        ));
        for fit in [&l.adopted_fit, &l.printed_fit] {
            out.push_str(&format!(
                "  fit to {} structure: relative residual {:.2e}{}\n",
                fit.form.name(),
                fit.residual,
                if fit.fits {
                    " (fits)"
                } else {
                    " (does not fit)"
                }
            ));
            if fit.fits {
                out.push_str(&format!(
                    "    k_x = {} (vertical {}), k_v = {} (vertical {})\n    k_q = {}\n    k_omega = {}\n",
                    fmt_g(fit.gains.k_x),
                    fmt_g(fit.k_x_vertical),
                    fmt_g(fit.gains.k_v),
                    fmt_g(fit.k_v_vertical),
                    fmt_list(&fit.gains.k_q.iter().map(|x| (x * 1e6).round() / 1e6).collect::<Vec<_>>()),
                    fmt_list(&fit.gains.k_omega.iter().map(|x| (x * 1e6).round() / 1e6).collect::<Vec<_>>())
                ));
                if !fit.paper_structure {
                    out.push_str("    (the vertical gains differ from the horizontal ones: not exactly k_x I3, k_v I3)\n");
                }
            }
        }
        if !l.adopted_fit.fits && !l.printed_fit.fits {
            out.push_str("  full gain matrix K (du = -K z):\n");
            for row in 0..s.k.nrows() {
                let items: Vec<String> = (0..s.k.ncols())
                    .map(|c| format!("{:.6e}", s.k[(row, c)]))
                    .collect();
                out.push_str(&format!("    [{}]\n", items.join(", ")));
            }
        }
        out.push_str("  closed loop A - B K:\n");
        render_spectrum(&mut out, &s.spectrum, "    ");
    }
    out
}
