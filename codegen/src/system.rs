//! Traces the model into one graph per link count: forward dynamics, tangent-space Jacobians and
//! the linearized state-error dynamics `(A, B)`.
//!
//! Tangent coordinates (the contract with `verify::chart`), dimension `12 + 4n`:
//! `[dx, dv, eta, dOmega, xi_1..xi_n, domega_1..domega_n]`, with `R -> R exp(hat(eta))` and
//! `(q_i, omega_i) -> (exp(hat(xi_i)) q_i, exp(hat(xi_i)) (omega_i + domega_i))`; `xi_i` and
//! `domega_i` are 2-vectors in the basis of [`model::tangent_basis`]. Input tangent: `[df, dM]`.

use crate::budget::Rolled;
use crate::expr::{with_graph, ExprId, Graph, Sym, SymbolKind};
use crate::fault::Fault;
use crate::model::{self, accel_dim, tangent_dim, Input, Params, State};
use crate::scalar::{la, Scalar, V3};
use crate::spec::{Catalog, FunctionSpec};

/// Numeric parameter values folded into the generated code (`--bake`).
#[derive(Clone, Debug, PartialEq)]
pub struct BakedParams {
    /// Quadrotor mass.
    pub m: f64,
    /// Inertia rows.
    pub j: [[f64; 3]; 3],
    /// Gravity.
    pub g: f64,
    /// Link masses.
    pub mi: Vec<f64>,
    /// Link lengths.
    pub li: Vec<f64>,
}

/// Which expression each emitted function computes, in output order.
#[derive(Clone, Debug)]
pub struct Traced {
    /// The graph holding every expression of the module.
    pub graph: Graph,
    /// Number of links.
    pub n: usize,
    /// Forward dynamics, flattened as `[xdd, Omega_dot, omega_dot_i, qdd_i, T_i]`.
    pub accel: Vec<ExprId>,
    /// `d accel / d state-tangent`, row-major, `accel_dim x tangent_dim`.
    pub jac_state: Vec<Vec<ExprId>>,
    /// `d accel / d input`, `accel_dim x 4`.
    pub jac_input: Vec<Vec<ExprId>>,
    /// The columns of `jac_state` that are emitted two at a time ([`PairedColumns`]).
    pub jac_pairs: Vec<PairedColumns>,
    /// Linearized error dynamics `A`, `tangent_dim x tangent_dim`.
    pub a: Vec<Vec<ExprId>>,
    /// Input matrix `B`, `tangent_dim x 4`.
    pub b: Vec<Vec<ExprId>>,
    /// Names for notable intermediate values (tensions, pivots), used by the emitter.
    pub names: Vec<(ExprId, String)>,
    /// Controller outputs `[f, M(3), status, A(3), A_dot(3), A_ddot(3), R_c (9, rows),
    /// Omega_c(3), Omega_c_dot(3), e_R(3), e_Omega(3)]` (see [`CONTROL_LAYOUT`]).
    pub control: Vec<ExprId>,
    /// Flat map outputs `[status, state (18 + 6n), f, M(3), T_1..n, Omega_dot(3), reference
    /// (30 + 12n)]`, `56 + 19n` values ([`crate::flat::FlatMap::flatten`]); the inputs are the
    /// symbols `jets.payload[k][c]` (`k = 0..2n+4`) and `jets.b1d[k][c]` (`k = 0..2`).
    pub flat: Vec<ExprId>,
    /// Tracking controller outputs, the layout of `control` ([`CONTROL_LAYOUT`]); the
    /// reference is read from the symbols `reference.x[k][c]`, `reference.q[i][k][c]`,
    /// `reference.a[k][c]` and `reference.b1d[k][c]`.
    pub track: Vec<ExprId>,
    /// The input nodes in the slice layouts of the generated crate's `slice.rs`: parameters
    /// `[m, J, g, m_i, l_i]` (constants when baked), state `[x, v, R, Omega, q_i, omega_i]`,
    /// input `[f, M]`.
    pub inputs: [Vec<ExprId>; 3],
    /// The declarations of the traced functions and of their types.
    pub catalog: Catalog,
    /// Every traced function's outputs, in the order of `catalog.functions`.
    pub functions: Vec<TracedFunction>,
    /// For the rolled `step_jacobian` ([`crate::spec::Order::StageLoops`]): `[x_ddot,
    /// Omega_dot, omega_dot_i]` of the forward dynamics (`6 + 3 n` values), then their derivatives
    /// along the ambient direction whose symbols are `ds.x[k]`, .., `du.moment[k]` (empty
    /// otherwise).
    pub dynamics_tangent: Vec<ExprId>,
}

/// The traced outputs of one function of a [`Traced`].
#[derive(Clone, Debug)]
pub struct TracedFunction {
    /// The function's name.
    pub name: String,
    /// Its outputs in the layout of its output record (an error status first); for a
    /// directional Jacobian ([`crate::spec::Delivery::Directional`]) its tangent rows along the
    /// unit direction `direction`.
    pub outputs: Vec<ExprId>,
    /// The symbols `d[k]` of a directional Jacobian's direction (empty otherwise).
    pub direction: Vec<ExprId>,
    /// For a body of the runtime's jet loops ([`crate::spec::Order::JetLoops`]): the
    /// parameter-only values they read, in the order of `flat_jets::JetParams` (empty otherwise).
    pub jet_params: Vec<ExprId>,
}

impl Traced {
    /// The traced function `name`.
    pub fn function(&self, name: &str) -> Option<&TracedFunction> {
        self.functions.iter().find(|f| f.name == name)
    }
}

/// Two neighbouring columns `column`, `column + 1` of `jac_state` as one expression per row of
/// symbolic seeds: the same operations on two lanes, which the emitter writes as SIMD pairs.
#[derive(Clone, Debug)]
pub struct PairedColumns {
    /// The first of the two columns.
    pub column: usize,
    /// Each seed symbol with its value in the two columns.
    pub seeds: Vec<(ExprId, [ExprId; 2])>,
    /// The two columns' entries, one expression per output row, in terms of the seeds.
    pub rows: Vec<ExprId>,
    /// The same two columns of the linearization `A`, one expression per tangent row.
    pub lin_rows: Vec<ExprId>,
}

/// Symbols are named by their access path in the emitted code (`s.x[0]`, `p.mi[2]`).
fn v3(path: &str, kind: SymbolKind) -> V3<Sym> {
    [0, 1, 2].map(|k| Sym::symbol(&format!("{path}[{k}]"), kind))
}

fn m3(path: &str, kind: SymbolKind) -> [[Sym; 3]; 3] {
    [0, 1, 2].map(|a| [0, 1, 2].map(|b| Sym::symbol(&format!("{path}[{a}][{b}]"), kind)))
}

/// Traces the module for `n` links with every built-in function (the declared ones of
/// [`crate::declared`] included); parameters are symbols unless `baked`.
pub fn trace(n: usize, baked: Option<&BakedParams>) -> Traced {
    let rolled = crate::budget::Rolling::Auto.at(n, crate::ScalarType::F64);
    match trace_seeded(
        n,
        baked,
        Fault::None,
        None,
        &crate::declared::builtin(),
        rolled,
    ) {
        Ok(t) => t,
        // The built-in declarations are checked by the tests; a failure is a generator bug.
        Err(e) => panic!("the built-in declarations do not trace: {e}"),
    }
}

/// [`trace`] with a seeded fault (`faults` feature: for the checks of the checks only).
#[cfg(feature = "faults")]
pub fn trace_with_fault(n: usize, baked: Option<&BakedParams>, fault: Fault) -> Traced {
    let rolled = crate::budget::Rolling::Auto.at(n, crate::ScalarType::F64);
    match trace_seeded(n, baked, fault, None, &crate::declared::builtin(), rolled) {
        Ok(t) => t,
        Err(e) => panic!("the built-in declarations do not trace: {e}"),
    }
}

/// Traces the functions `options` asks for: the built-in ones it selects and its declarations.
pub fn trace_options(options: &crate::Options) -> Result<Traced, crate::GenError> {
    let mut decls = crate::declared::builtin();
    decls.extend(options.declared.iter().cloned());
    trace_seeded(
        options.links,
        options.baked.as_ref(),
        Fault::None,
        options.functions.as_deref(),
        &decls,
        options.rolling.at(options.links, options.scalar),
    )
}

/// [`trace_options`] with a seeded fault (`faults` feature: for the checks of the checks only).
#[cfg(feature = "faults")]
pub fn trace_options_with_fault(
    options: &crate::Options,
    fault: Fault,
) -> Result<Traced, crate::GenError> {
    let mut decls = crate::declared::builtin();
    decls.extend(options.declared.iter().cloned());
    trace_seeded(
        options.links,
        options.baked.as_ref(),
        fault,
        options.functions.as_deref(),
        &decls,
        options.rolling.at(options.links, options.scalar),
    )
}

/// [`trace_options`]'s work: `select` names the functions to emit (every one when `None`);
/// `rolled`: the matrix functions in their rolled form ([`crate::budget::Rolling`]).
pub(crate) fn trace_seeded(
    n: usize,
    baked: Option<&BakedParams>,
    fault: Fault,
    select: Option<&[String]>,
    decls: &[crate::declare::Declaration],
    rolled: Rolled,
) -> Result<Traced, crate::GenError> {
    let catalog = catalog_of(decls, select, rolled)?;
    let which = |name: &str| catalog.function(name).is_some();
    let groups = Groups {
        jacobians: (which("jacobians") && !rolled.jacobians)
            || (which("linearize") && !rolled.linearize),
        rolled_jacobians: which("jacobians") && rolled.jacobians,
        rolled_linearize: which("linearize") && rolled.linearize,
        control: which("control"),
        flat: which("flat_map"),
        rolled_flat: which("flat_map") && rolled.flat_map,
        track: which("track"),
        dynamics_tangent: which("step_jacobian") && rolled.step,
    };
    let decls: Vec<&crate::declare::Declaration> = decls
        .iter()
        .filter(|d| which(d.name()) || d.jacobian_name().is_some_and(|j| which(&j)))
        .collect();
    let (traced, graph) = with_graph(Graph::new(), || {
        trace_in_scope(n, baked, fault, &groups, &decls)
    });
    let (parts, declared) = traced;
    let (
        accel,
        (jac_state, jac_input, jac_pairs),
        a,
        b,
        names,
        inputs,
        (control, (flat, jet_params), track),
    ) = parts;
    let mut declared = declared?;
    let dynamics_tangent = match declared.iter().position(|(k, _)| k == DYNAMICS_TANGENT) {
        Some(at) => declared.remove(at).1 .0,
        None => Vec::new(),
    };
    let flatten = |m: &[Vec<ExprId>]| m.iter().flatten().copied().collect::<Vec<_>>();
    let mut functions = Vec::new();
    for f in &catalog.functions {
        let (outputs, direction) = match f.name.as_str() {
            "forward_dynamics" => (accel.clone(), Vec::new()),
            "jacobians" if !rolled.jacobians => (
                [flatten(&jac_state), flatten(&jac_input)].concat(),
                Vec::new(),
            ),
            "linearize" if !rolled.linearize => ([flatten(&a), flatten(&b)].concat(), Vec::new()),
            "control" => (control.clone(), Vec::new()),
            "flat_map" => (flat.clone(), Vec::new()),
            "track" => (track.clone(), Vec::new()),
            name => match declared.iter().find(|(k, _)| k == name) {
                Some((_, t)) => t.clone(),
                None => {
                    return Err(crate::GenError::Internal(format!(
                        "no trace of the function `{name}`"
                    )))
                }
            },
        };
        let jet_params = match f.order {
            crate::spec::Order::JetLoops => jet_params.clone(),
            _ => Vec::new(),
        };
        functions.push(TracedFunction {
            name: f.name.clone(),
            outputs,
            direction,
            jet_params,
        });
    }
    Ok(Traced {
        graph,
        n,
        accel,
        jac_state,
        jac_input,
        jac_pairs,
        a,
        b,
        names,
        control,
        flat,
        track,
        inputs,
        catalog,
        functions,
        dynamics_tangent,
    })
}

/// The built-in declared functions with a rolled form ([`crate::spec::Order::StageLoops`]).
const ROLLED_STEP: [&str; 2] = ["step", "step_jacobian"];

/// The declarations of a module: the built-in ones and `decls`, those `select` names (every one
/// when `None`); the matrix functions `rolled` names in their rolled form.
pub(crate) fn catalog_of(
    decls: &[crate::declare::Declaration],
    select: Option<&[String]>,
    rolled: Rolled,
) -> Result<Catalog, crate::GenError> {
    let mut builtin = Catalog::builtin();
    for f in &mut builtin.functions {
        match f.name.as_str() {
            "jacobians" if rolled.jacobians => crate::spec::builtin::roll_jacobians(f),
            "linearize" if rolled.linearize => crate::spec::builtin::roll_linearize(f),
            "flat_map" if rolled.flat_map => crate::spec::builtin::roll_flat_map(f),
            _ => {}
        }
    }
    let (types, mut declared) = crate::declare::specs(decls, &builtin)?;
    for f in &mut declared {
        if rolled.step && ROLLED_STEP.contains(&f.name.as_str()) {
            crate::spec::builtin::roll_step(f);
        }
    }
    let mut catalog = builtin;
    catalog.types.extend(types);
    catalog.functions.extend(declared);
    if let Some(names) = select {
        if let Some(unknown) = names.iter().find(|x| catalog.function(x).is_none()) {
            return Err(crate::GenError::UnknownFunction(unknown.clone()));
        }
        // The rolled step calls `Model::forward_dynamics`, which its module emits too.
        let calls_dynamics = rolled.step && names.iter().any(|x| x == "step");
        catalog.functions.retain(|f: &FunctionSpec| {
            names.contains(&f.name) || (calls_dynamics && f.name == "forward_dynamics")
        });
    }
    Ok(catalog)
}

/// Which groups of the built-in trace a module needs (the forward dynamics is always traced:
/// the Jacobians, the controllers and the declared functions read it).
struct Groups {
    jacobians: bool,
    rolled_jacobians: bool,
    rolled_linearize: bool,
    control: bool,
    flat: bool,
    /// The flat map in its rolled form: also its [`TracedFunction::jet_params`].
    rolled_flat: bool,
    track: bool,
    /// The rolled step's Jacobian: also [`Traced::dynamics_tangent`].
    dynamics_tangent: bool,
}

/// The name of the private method of the forward dynamics' derivative along an ambient
/// direction ([`Traced::dynamics_tangent`]).
pub(crate) const DYNAMICS_TANGENT: &str = "forward_dynamics_tangent";

/// The ambient velocities of the state's and input's symbols along the direction `(ds, du)`:
/// each symbol `s.x[0]` moves at the symbol `ds.x[0]` of the same path below `ds` or `du`.
fn dynamics_seeds(sy: &crate::declare::Symbols) -> Vec<(ExprId, ExprId)> {
    let n = sy.state.q.len();
    let kind = SymbolKind::Runtime;
    let ds = State {
        x: v3("ds.x", kind),
        v: v3("ds.v", kind),
        r: m3("ds.r", kind),
        omega_body: v3("ds.omega_body", kind),
        q: (0..n).map(|i| v3(&format!("ds.q[{i}]"), kind)).collect(),
        omega: (0..n)
            .map(|i| v3(&format!("ds.omega[{i}]"), kind))
            .collect(),
    };
    let du = Input {
        f: Sym::symbol("du.f", kind),
        moment: v3("du.moment", kind),
    };
    let leaves = |s: &State<Sym>, u: &Input<Sym>| -> Vec<ExprId> {
        s.x.iter()
            .chain(&s.v)
            .chain(s.r.iter().flatten())
            .chain(&s.omega_body)
            .chain(s.q.iter().flatten())
            .chain(s.omega.iter().flatten())
            .chain(std::iter::once(&u.f))
            .chain(&u.moment)
            .map(|s| s.id())
            .collect()
    };
    let moving = leaves(&sy.state, &sy.input);
    moving.into_iter().zip(leaves(&ds, &du)).collect()
}

/// Names and lengths of the controller outputs, in order.
pub const CONTROL_LAYOUT: [(&str, usize); 11] = [
    ("f", 1),
    ("moment", 3),
    ("status", 1),
    ("a", 3),
    ("a_dot", 3),
    ("a_ddot", 3),
    ("r_c", 9),
    ("omega_body_c", 3),
    ("omega_body_c_dot", 3),
    ("e_r", 3),
    ("e_omega_body", 3),
];

/// The controller gains as symbols `gains.k_x`, ... (shared by `control` and `track`).
pub(crate) fn gain_symbols(n: usize) -> crate::control::Gains<Sym> {
    use SymbolKind::Runtime;
    crate::control::Gains {
        k_x: Sym::symbol("gains.k_x", Runtime),
        k_v: Sym::symbol("gains.k_v", Runtime),
        k_q: (0..n)
            .map(|i| Sym::symbol(&format!("gains.k_q[{i}]"), Runtime))
            .collect(),
        k_omega: (0..n)
            .map(|i| Sym::symbol(&format!("gains.k_omega[{i}]"), Runtime))
            .collect(),
        k_r: Sym::symbol("gains.k_r", Runtime),
        k_omega_body: Sym::symbol("gains.k_omega_body", Runtime),
    }
}

/// The set point as symbols `target.x_d[k]`, `target.b1d[k]`.
pub(crate) fn target_symbols() -> crate::control::Target<Sym> {
    use SymbolKind::Runtime;
    crate::control::Target {
        x_d: v3("target.x_d", Runtime),
        b1d: v3("target.b1d", Runtime),
    }
}

/// The tracking reference as symbols `reference.x[k][c]`, `reference.q[i][k][c]`,
/// `reference.a[k][c]`, `reference.b1d[k][c]`.
pub(crate) fn reference_symbols(n: usize) -> crate::control::Reference<Sym> {
    use SymbolKind::Runtime;
    let jets = |path: String, k: usize| -> Vec<V3<Sym>> {
        (0..k)
            .map(|j| v3(&format!("{path}[{j}]"), Runtime))
            .collect()
    };
    let four = |v: Vec<V3<Sym>>| [v[0], v[1], v[2], v[3]];
    let three = |v: Vec<V3<Sym>>| [v[0], v[1], v[2]];
    crate::control::Reference {
        x: four(jets("reference.x".into(), 4)),
        q: (0..n)
            .map(|i| four(jets(format!("reference.q[{i}]"), 4)))
            .collect(),
        a: three(jets("reference.a".into(), 3)),
        b1d: three(jets("reference.b1d".into(), 3)),
    }
}

/// The flat map's inputs as symbols `jets.payload[k][c]` (`k = 0..=2n+4`), `jets.b1d[k][c]`.
pub(crate) fn jet_symbols(n: usize) -> (Vec<V3<Sym>>, [V3<Sym>; 3]) {
    use SymbolKind::Runtime;
    let payload: Vec<V3<Sym>> = (0..=crate::flat::flat_order(n))
        .map(|k| v3(&format!("jets.payload[{k}]"), Runtime))
        .collect();
    let b1d = [0, 1, 2].map(|k| v3(&format!("jets.b1d[{k}]"), Runtime));
    (payload, b1d)
}

/// The time seeds of a reference: `ref.x[k] -> ref.x[k+1]`, `ref.q[i][k] -> ref.q[i][k+1]`,
/// `ref.a[k] -> ref.a[k+1]`, `ref.b1d[k] -> ref.b1d[k+1]`.
pub(crate) fn reference_time_seeds(
    reference: &crate::control::Reference<Sym>,
) -> Vec<(ExprId, ExprId)> {
    time_seeds(reference, Fault::None)
}

fn time_seeds(reference: &crate::control::Reference<Sym>, fault: Fault) -> Vec<(ExprId, ExprId)> {
    let mut seeds = Vec::new();
    let mut seed = |from: V3<Sym>, to: V3<Sym>| {
        for c in 0..3 {
            seeds.push((from[c].id(), to[c].id()));
        }
    };
    for k in 0..3 {
        seed(reference.x[k], reference.x[k + 1]);
        for q in &reference.q {
            if !(fault == Fault::TrackingTimeSeedDropped && k == 1) {
                seed(q[k], q[k + 1]);
            }
        }
    }
    for k in 0..2 {
        seed(reference.a[k], reference.a[k + 1]);
        seed(reference.b1d[k], reference.b1d[k + 1]);
    }
    seeds
}

/// The set-point controller of Section IV (`Model::control`): the tracking controller about
/// the constant reference of the target, [`crate::control::Reference::hover`], whose zero
/// derivatives need no time seeds; hash-consing folds the reference away, so it is eq. (A)
/// operation for operation.
fn trace_control(n: usize, params: &Params<Sym>, state: &State<Sym>, fault: Fault) -> Vec<ExprId> {
    let target = target_symbols();
    let reference = crate::control::Reference::hover(params, &target);
    trace_controller(params, state, &gain_symbols(n), &reference, &[], fault)
}

/// The tracking controller (`Model::track`) about the symbols of `Reference`, with the time
/// seeds `ref.x[k] -> ref.x[k+1]`, `ref.q[i][k] -> ref.q[i][k+1]`, `ref.a[k] -> ref.a[k+1]`,
/// `ref.b1d[k] -> ref.b1d[k+1]`.
fn trace_track(n: usize, params: &Params<Sym>, state: &State<Sym>, fault: Fault) -> Vec<ExprId> {
    let reference = reference_symbols(n);
    let seeds = time_seeds(&reference, fault);
    trace_controller(params, state, &gain_symbols(n), &reference, &seeds, fault)
}

/// [`trace_controller`] without a fault, as symbols: the controllers a declared function reads.
pub(crate) fn controller(
    params: &Params<Sym>,
    state: &State<Sym>,
    gains: &crate::control::Gains<Sym>,
    reference: &crate::control::Reference<Sym>,
    time_seeds: &[(ExprId, ExprId)],
) -> Vec<Sym> {
    trace_controller(params, state, gains, reference, time_seeds, Fault::None)
        .into_iter()
        .map(Sym)
        .collect()
}

/// Traces the geometric controller of Section IV about `reference` with the exact feed-forward
/// terms: `A_dot`, `A_ddot`, `Omega_c`, `Omega_c_dot` are total time derivatives, the Lie
/// derivative along the closed-loop flow plus the reference's `time_seeds`.
fn trace_controller(
    params: &Params<Sym>,
    state: &State<Sym>,
    gains: &crate::control::Gains<Sym>,
    reference: &crate::control::Reference<Sym>,
    time_seeds: &[(ExprId, ExprId)],
    fault: Fault,
) -> Vec<ExprId> {
    use crate::control;
    let n = state.q.len();
    let mut a = control::tracking_force(gains, reference, state);
    if fault == Fault::TrackingLinkGainSign {
        // Subtracts twice the last link's direction term `k_q_n P (q_n - q_n,ref)`: its sign
        // flipped (zero on the trajectory and at hover).
        let i = n - 1;
        let d = la::sub(state.q[i], reference.q[i][0]);
        let term = la::scale(gains.k_q[i], [d[0], d[1], Sym::zero()]);
        a = la::sub(a, la::scale(Sym::from_f64(2.0), term));
    }
    let re3 = [state.r[0][2], state.r[1][2], state.r[2][2]];
    let f = -la::dot(a, re3);
    // The closed-loop flow: x' = v, v' = xdd, R' = R hat(Omega), q' = omega x q, omega' = omega_dot
    // under the thrust f (the moment does not reach these derivatives).
    let acc = model::forward_dynamics(
        params,
        state,
        &Input {
            f,
            moment: [Sym::zero(); 3],
        },
    );
    let rdot = la::mat_mul(&state.r, &la::hat(state.omega_body));
    let mut seeds = Vec::new();
    for k in 0..3 {
        seeds.push((state.x[k].id(), state.v[k].id()));
        seeds.push((state.v[k].id(), acc.xdd[k].id()));
        for c in 0..3 {
            seeds.push((state.r[k][c].id(), rdot[k][c].id()));
        }
    }
    for i in 0..n {
        let qdot = la::cross(state.omega[i], state.q[i]);
        for k in 0..3 {
            seeds.push((state.q[i][k].id(), qdot[k].id()));
            seeds.push((state.omega[i][k].id(), acc.omega_dot[i][k].id()));
        }
    }
    seeds.extend_from_slice(time_seeds);
    let lie = |e: &[Sym]| -> Vec<Sym> {
        let ids: Vec<ExprId> = e.iter().map(|s| s.id()).collect();
        crate::expr::current(|g| g.jvp(&ids, &seeds))
            .into_iter()
            .map(Sym)
            .collect()
    };
    let to3 = |v: Vec<Sym>| [v[0], v[1], v[2]];
    let a_dot = to3(lie(&a));
    let a_ddot = to3(lie(&a_dot));
    let (rc, a2, s2) = control::commanded_attitude(a, reference.b1d[0]);
    let rc_flat: Vec<Sym> = rc.iter().flatten().copied().collect();
    let rc_dot_flat = lie(&rc_flat);
    let rc_dot = [0, 1, 2].map(|i| [0, 1, 2].map(|j| rc_dot_flat[3 * i + j]));
    let wc = control::vee(&la::mat_mul(&control::transpose(&rc), &rc_dot));
    let wc_dot = to3(lie(&wc));

    // Singular cases: |A| -> 0 or b1d parallel to b3c. Hold the attitude and damp the body rate.
    // The floors of the flat map (`control::thrust_check`, `control::heading_check`).
    let m00 = params.mi.iter().fold(params.m, |acc, &mi| acc + mi);
    let c_thrust = control::thrust_check(a2, m00, params.g);
    let c_heading = if fault == Fault::HeadingFloorAbsolute {
        // A seeded fault: the floor not scaled by |b1d|.
        let sine = Sym::from_f64(control::MIN_HEADING_SINE);
        control::norm_check(s2, sine * sine)
    } else {
        control::heading_check(s2, reference.b1d[0])
    };
    let pick = |normal: Sym, fallback: Sym| {
        Sym::select(c_thrust, Sym::select(c_heading, normal, fallback), fallback)
    };
    let zero = Sym::zero();
    let rc_safe = [0, 1, 2].map(|i| [0, 1, 2].map(|j| pick(rc[i][j], state.r[i][j])));
    let wc_safe = wc.map(|v| pick(v, zero));
    let wc_dot_safe = wc_dot.map(|v| pick(v, zero));
    let status = Sym::select(
        c_thrust,
        Sym::select(c_heading, zero, Sym::from_f64(2.0)),
        Sym::one(),
    );
    let (mut m, e_r, e_w) = control::moment(
        &params.j,
        gains,
        &state.r,
        &rc_safe,
        state.omega_body,
        wc_safe,
        wc_dot_safe,
    );
    if fault == Fault::FeedForwardDropped {
        // Adds back `J hat(Omega) R^T R_c Omega_c`, which eq. (Mi) subtracts.
        let rt_rc = la::mat_mul(&control::transpose(&state.r), &rc_safe);
        let w_wc = la::cross(state.omega_body, la::mat_vec(&rt_rc, wc_safe));
        m = la::add(m, la::mat_vec(&params.j, w_wc));
    }
    let mut out = vec![f];
    out.extend(m);
    out.push(status);
    out.extend(a);
    out.extend(a_dot);
    out.extend(a_ddot);
    out.extend(rc_safe.iter().flatten().copied());
    out.extend(wc_safe);
    out.extend(wc_dot_safe);
    out.extend(e_r);
    out.extend(e_w);
    out.into_iter().map(|s| s.id()).collect()
}

/// Traces the flat map ([`crate::flat`]) on the symbols of `FlatInput`.
fn trace_flat(n: usize, params: &Params<Sym>, fault: Fault) -> Vec<ExprId> {
    let (payload, b1d) = jet_symbols(n);
    crate::flat::flat_map_with(params, &payload, &b1d, fault)
        .flatten()
        .into_iter()
        .map(|s| s.id())
        .collect()
}

type Matrix = Vec<Vec<ExprId>>;
type Parts = (
    Vec<ExprId>,
    (Matrix, Matrix, Vec<PairedColumns>),
    Matrix,
    Matrix,
    Vec<(ExprId, String)>,
    [Vec<ExprId>; 3],
    // control, (flat map, its jet parameters), track
    (Vec<ExprId>, (Vec<ExprId>, Vec<ExprId>), Vec<ExprId>),
);

/// Declared functions traced: (name, (outputs, direction symbols)), their Jacobians included.
type DeclaredTraces = Result<Vec<(String, (Vec<ExprId>, Vec<ExprId>))>, crate::GenError>;

fn trace_in_scope(
    n: usize,
    baked: Option<&BakedParams>,
    fault: Fault,
    groups: &Groups,
    decls: &[&crate::declare::Declaration],
) -> (Parts, DeclaredTraces) {
    use SymbolKind::{Param, Runtime};
    let params = match baked {
        Some(b) => Params {
            m: Sym::constant(b.m),
            j: b.j.map(|row| row.map(Sym::constant)),
            g: Sym::constant(b.g),
            mi: b.mi.iter().map(|&v| Sym::constant(v)).collect(),
            li: b.li.iter().map(|&v| Sym::constant(v)).collect(),
        },
        None => Params {
            m: Sym::symbol("p.m", Param),
            j: m3("p.j", Param),
            g: Sym::symbol("p.g", Param),
            mi: (0..n)
                .map(|i| Sym::symbol(&format!("p.mi[{i}]"), Param))
                .collect(),
            li: (0..n)
                .map(|i| Sym::symbol(&format!("p.li[{i}]"), Param))
                .collect(),
        },
    };
    let state = State {
        x: v3("s.x", Runtime),
        v: v3("s.v", Runtime),
        r: m3("s.r", Runtime),
        omega_body: v3("s.omega_body", Runtime),
        q: (0..n).map(|i| v3(&format!("s.q[{i}]"), Runtime)).collect(),
        omega: (0..n)
            .map(|i| v3(&format!("s.omega[{i}]"), Runtime))
            .collect(),
    };
    let input = Input {
        f: Sym::symbol("u.f", Runtime),
        moment: v3("u.moment", Runtime),
    };
    // model::forward_dynamics_with, in its three steps: the solve is differentiated implicitly.
    let system = model::tension_system(&params, &state, &input, fault);
    let tension = model::thomas(&system.diag, &system.off, &system.rhs);
    let acc = model::accelerations(&params, &state, &input, tension.clone(), fault);
    let accel: Vec<ExprId> = acc.flatten().iter().map(|s| s.id()).collect();
    let mut names = Vec::new();
    for (i, t) in acc.tension.iter().enumerate() {
        names.push((t.id(), format!("tension_{i}")));
    }

    let (jac_state, jac_input, jac_pairs, a, b) = if groups.jacobians {
        trace_jacobians(n, &state, &input, &acc, &system, &tension, &accel, fault)
    } else {
        Default::default()
    };
    let slice_params: Vec<ExprId> = std::iter::once(params.m)
        .chain(params.j.iter().flatten().copied())
        .chain([params.g])
        .chain(params.mi.iter().copied())
        .chain(params.li.iter().copied())
        .map(|s| s.id())
        .collect();
    let slice_state: Vec<ExprId> = state
        .x
        .iter()
        .chain(&state.v)
        .chain(state.r.iter().flatten())
        .chain(&state.omega_body)
        .chain(state.q.iter().flatten())
        .chain(state.omega.iter().flatten())
        .map(|s| s.id())
        .collect();
    let slice_input: Vec<ExprId> = std::iter::once(input.f)
        .chain(input.moment)
        .map(|s| s.id())
        .collect();
    let inputs = [slice_params, slice_state, slice_input];
    let control = if groups.control {
        trace_control(n, &params, &state, fault)
    } else {
        Vec::new()
    };
    let flat = if groups.flat {
        trace_flat(n, &params, fault)
    } else {
        Vec::new()
    };
    let jet_params = if groups.rolled_flat {
        crate::flat::jet_params(&params)
            .iter()
            .map(|s| s.id())
            .collect()
    } else {
        Vec::new()
    };
    let track = if groups.track {
        trace_track(n, &params, &state, fault)
    } else {
        Vec::new()
    };
    let jacobians = (jac_state, jac_input, jac_pairs);
    let symbols = crate::declare::Symbols {
        params,
        state,
        input,
    };
    // The rolled matrix functions: the forward dynamics' derivative along a symbolic tangent
    // direction `d` (state tangent coordinates, then `[df, dM]`), which the emitted loop sets to
    // each unit direction in turn; `linearize` adds the chart's terms along it.
    let along = || {
        let dir: Vec<Sym> = (0..tangent_dim(n) + 4)
            .map(|k| Sym::symbol(&format!("d[{k}]"), Runtime))
            .collect();
        let seeds = crate::declare::tangent_seeds(&["State", "Input"], &symbols, &dir);
        let rows = crate::expr::current(|g| g.jvp(&accel, &seeds));
        (dir, rows)
    };
    let ids = |v: &[Sym]| v.iter().map(|s| s.id()).collect::<Vec<_>>();
    let mut rolled = Vec::new();
    if groups.rolled_jacobians {
        let (dir, rows) = along();
        rolled.push(("jacobians".to_string(), (rows, ids(&dir))));
    }
    if groups.rolled_linearize {
        let (dir, rows) = along();
        let state = &symbols.state;
        let bases: Vec<(V3<Sym>, V3<Sym>)> =
            state.q.iter().map(|q| model::tangent_basis(*q)).collect();
        let jac: Vec<Sym> = rows.into_iter().map(Sym).collect();
        let direction = Direction::along(&dir, n, &bases);
        let column = linearization_column(n, state, &acc, &bases, &jac, &direction, fault);
        rolled.push(("linearize".to_string(), (ids(&column), ids(&dir))));
    }
    if groups.dynamics_tangent {
        let rates = &accel[..6 + 3 * n];
        let seeds = dynamics_seeds(&symbols);
        let tangent = crate::expr::current(|g| g.jvp(rates, &seeds));
        rolled.push((
            DYNAMICS_TANGENT.to_string(),
            ([rates, &tangent].concat(), Vec::new()),
        ));
    }
    let declared = decls
        .iter()
        .map(|d| {
            let t = crate::declare::trace(d, n, &symbols, fault)?;
            let mut out = vec![(d.name().to_string(), (t.outputs, Vec::new()))];
            if let (Some(name), Some(j)) = (d.jacobian_name(), t.jacobian) {
                out.push((name, j));
            }
            Ok(out)
        })
        .collect::<Result<Vec<_>, crate::declare::DeclarationError>>()
        .map(|v| v.into_iter().flatten().chain(rolled).collect())
        .map_err(crate::GenError::from);
    (
        (
            accel,
            jacobians,
            a,
            b,
            names,
            inputs,
            (control, (flat, jet_params), track),
        ),
        declared,
    )
}

/// The Jacobians of the forward dynamics (their paired columns included) and the linearization.
#[allow(clippy::too_many_arguments)]
fn trace_jacobians(
    n: usize,
    state: &State<Sym>,
    input: &Input<Sym>,
    acc: &model::Accel<Sym>,
    system: &model::TensionSystem<Sym>,
    tension: &[Sym],
    accel: &[ExprId],
    fault: Fault,
) -> (Matrix, Matrix, Vec<PairedColumns>, Matrix, Matrix) {
    use SymbolKind::Runtime;
    let one = Sym::one();
    let id = |s: Sym| s.id();
    let bases: Vec<(V3<Sym>, V3<Sym>)> = state.q.iter().map(|q| model::tangent_basis(*q)).collect();

    // Seeds of the ambient symbols along each state tangent coordinate.
    let mut columns: Vec<Vec<(ExprId, ExprId)>> = Vec::with_capacity(tangent_dim(n));
    for k in 0..3 {
        columns.push(vec![(id(state.x[k]), id(one))]);
    }
    for k in 0..3 {
        columns.push(vec![(id(state.v[k]), id(one))]);
    }
    for k in 0..3 {
        // d R = R hat(e_k)
        let mut e = [Sym::zero(); 3];
        e[k] = one;
        let dr = la::mat_mul(&state.r, &la::hat(e));
        let mut seeds = Vec::new();
        for a in 0..3 {
            for b in 0..3 {
                seeds.push((id(state.r[a][b]), id(dr[a][b])));
            }
        }
        columns.push(seeds);
    }
    for k in 0..3 {
        columns.push(vec![(id(state.omega_body[k]), id(one))]);
    }
    for (i, (b1, b2)) in bases.iter().enumerate() {
        for b in [b1, b2] {
            let dq = la::cross(*b, state.q[i]);
            let dw = la::cross(*b, state.omega[i]);
            let mut seeds = Vec::new();
            for k in 0..3 {
                seeds.push((id(state.q[i][k]), id(dq[k])));
                seeds.push((id(state.omega[i][k]), id(dw[k])));
            }
            columns.push(seeds);
        }
    }
    for (i, (b1, b2)) in bases.iter().enumerate() {
        for b in [b1, b2] {
            columns.push((0..3).map(|k| (id(state.omega[i][k]), id(b[k]))).collect());
        }
    }
    let mut input_columns = vec![vec![(id(input.f), id(one))]];
    for k in 0..3 {
        input_columns.push(vec![(id(input.moment[k]), id(one))]);
    }

    // Along each direction: dK and dr (local: before the solve), then
    // dT = K^-1 (dr - dK T) with K's factorization shared (hash-consed) with the forward solve,
    // then the accelerations with T's derivative given: cheaper than differentiating the
    // elimination, whose pivots would each get a derivative per direction.
    let system_ids: Vec<ExprId> = system
        .diag
        .iter()
        .chain(&system.off)
        .chain(&system.rhs)
        .map(|s| s.id())
        .collect();
    let jvp_cols = |cols: &[Vec<(ExprId, ExprId)>]| -> Matrix {
        let cols: Vec<Vec<ExprId>> = cols
            .iter()
            .map(|seeds| {
                let dk: Vec<Sym> = crate::expr::current(|g| g.jvp(&system_ids, seeds))
                    .into_iter()
                    .map(Sym)
                    .collect();
                let (dd, rest) = dk.split_at(n);
                let (de, dr) = rest.split_at(n - 1);
                let dkt = model::tension_matvec(dd, de, tension);
                let z: Vec<Sym> = dr.iter().zip(&dkt).map(|(&a, &b)| a - b).collect();
                let dt = model::thomas(&system.diag, &system.off, &z);
                let known: Vec<(ExprId, ExprId)> = tension
                    .iter()
                    .zip(&dt)
                    .map(|(t, d)| (t.id(), d.id()))
                    .collect();
                crate::expr::current(|g| g.jvp_with(accel, seeds, &known))
            })
            .collect();
        transpose(&cols, accel.len())
    };
    let mut jac_state = jvp_cols(&columns);
    let jac_input = jvp_cols(&input_columns);

    // Each link's two `xi` columns, and its two `domega` columns, differ only in the basis
    // vector of their seeds: traced once with symbolic seeds `dq`, `dw` (the columns' values are
    // the lanes), they become one computation on pairs.
    let (dq, dw) = (v3("dq", Runtime), v3("dw", Runtime));
    let mut jac_pairs = Vec::with_capacity(2 * n);
    for (i, &(b1, b2)) in bases.iter().enumerate() {
        let (q, w) = (state.q[i], state.omega[i]);
        // The two columns' seeds of a link vector v along xi: b1 x v and b2 x v.
        let xi = |v: V3<Sym>| {
            let (c1, c2) = (la::cross(b1, v), la::cross(b2, v));
            [0, 1, 2].map(|k| [id(c1[k]), id(c2[k])])
        };
        let (sq, sw) = (xi(q), xi(w));
        let mut seeds = Vec::new();
        let mut moves = Vec::new();
        for k in 0..3 {
            moves.push((id(q[k]), id(dq[k])));
            moves.push((id(w[k]), id(dw[k])));
            seeds.push((id(dq[k]), sq[k]));
            seeds.push((id(dw[k]), sw[k]));
        }
        jac_pairs.push(paired(12 + 2 * i, seeds, jvp_cols(&[moves])));
        let moves: Vec<(ExprId, ExprId)> = (0..3).map(|k| (id(w[k]), id(dw[k]))).collect();
        let seeds = (0..3)
            .map(|k| (id(dw[k]), [id(b1[k]), id(b2[k])]))
            .collect();
        jac_pairs.push(paired(12 + 2 * n + 2 * i, seeds, jvp_cols(&[moves])));
    }

    if fault == Fault::TransposedJacobianBlock {
        for r in 0..3 {
            for c in 0..r {
                let (a, b) = (jac_state[3 + r][9 + c], jac_state[3 + c][9 + r]);
                jac_state[3 + r][9 + c] = b;
                jac_state[3 + c][9 + r] = a;
            }
        }
    }

    let (a, b) = linearization(n, state, acc, &bases, &jac_state, &jac_input, fault);
    // The paired columns of `A`: what tells the two apart beyond the Jacobian is the basis
    // vector of an `xi` column and the unit of a `domega` column, lane symbols `lb` and `le`.
    let (lb, le) = (
        v3("lb", Runtime),
        [0, 1].map(|k| Sym::symbol(&format!("le[{k}]"), Runtime)),
    );
    for p in &mut jac_pairs {
        let i = (p.column - 12) % (2 * n) / 2;
        let mut direction = Direction::zero(n);
        if p.column < 12 + 2 * n {
            let (b1, b2) = bases[i];
            p.seeds
                .extend((0..3).map(|k| (id(lb[k]), [id(b1[k]), id(b2[k])])));
            direction.swing[i] = lb;
        } else {
            let (one, zero) = (id(Sym::one()), id(Sym::zero()));
            p.seeds.push((id(le[0]), [one, zero]));
            p.seeds.push((id(le[1]), [zero, one]));
            direction.link_rate[i] = le;
        }
        let jac: Vec<Sym> = p.rows.iter().map(|&r| Sym(r)).collect();
        p.lin_rows = linearization_column(n, state, acc, &bases, &jac, &direction, fault)
            .into_iter()
            .map(|s| s.id())
            .collect();
    }
    (jac_state, jac_input, jac_pairs, a, b)
}

/// The paired columns from `column` whose rows `rows` (one column) are traced on the seeds.
fn paired(column: usize, seeds: Vec<(ExprId, [ExprId; 2])>, rows: Matrix) -> PairedColumns {
    PairedColumns {
        column,
        seeds,
        rows: rows.into_iter().map(|r| r[0]).collect(),
        lin_rows: Vec::new(),
    }
}

fn transpose(cols: &[Vec<ExprId>], rows: usize) -> Matrix {
    (0..rows)
        .map(|r| cols.iter().map(|c| c[r]).collect())
        .collect()
}

/// A tangent direction `delta` as the columns of `A` see it besides the pulled-back Jacobian
/// column (docs/generator.md): a unit column, a pair of columns with lane symbols, or a symbolic
/// direction (the rolled form). The input part of a column of `B` is in the Jacobian column only.
struct Direction {
    /// `dv`: `d(dx)/dt = dv`.
    dv: V3<Sym>,
    /// `eta`: `d(eta)/dt = ... - Omega x eta / 2`.
    eta: V3<Sym>,
    /// `dOmega`: `d(eta)/dt = Omega + dOmega + ...`.
    domega_body: V3<Sym>,
    /// Per link, the rotation `b = xi_1 b_1 + xi_2 b_2` of `xi_i`: the transport terms of
    /// `d(domega_i)/dt`.
    swing: Vec<V3<Sym>>,
    /// Per link, `domega_i` in its basis: `d(xi_i)/dt = omega_i + domega_i`.
    link_rate: Vec<[Sym; 2]>,
}

impl Direction {
    /// No state direction (`dx` alone, or the input).
    fn zero(n: usize) -> Direction {
        let z = Sym::zero();
        Direction {
            dv: [z; 3],
            eta: [z; 3],
            domega_body: [z; 3],
            swing: vec![[z; 3]; n],
            link_rate: vec![[z; 2]; n],
        }
    }

    /// The direction with state tangent coordinates `d` (its first [`tangent_dim`] entries),
    /// for `n` links with bases `bases`.
    fn along(d: &[Sym], n: usize, bases: &[(V3<Sym>, V3<Sym>)]) -> Direction {
        let (xi0, dw0) = (12, 12 + 2 * n);
        let v = |k: usize| [d[k], d[k + 1], d[k + 2]];
        Direction {
            dv: v(3),
            eta: v(6),
            domega_body: v(9),
            swing: bases
                .iter()
                .enumerate()
                .map(|(i, &(b1, b2))| {
                    let (c1, c2) = (d[xi0 + 2 * i], d[xi0 + 2 * i + 1]);
                    la::add(la::scale(c1, b1), la::scale(c2, b2))
                })
                .collect(),
            link_rate: (0..n)
                .map(|i| [d[dw0 + 2 * i], d[dw0 + 2 * i + 1]])
                .collect(),
        }
    }

    /// State tangent column `c` for `n` links with bases `bases`.
    fn unit(c: usize, n: usize, bases: &[(V3<Sym>, V3<Sym>)]) -> Direction {
        let d: Vec<Sym> = (0..tangent_dim(n))
            .map(|k| if k == c { Sym::one() } else { Sym::zero() })
            .collect();
        Direction::along(&d, n, bases)
    }
}

/// The column `[A B] delta` of the chart-pulled-back vector field at `delta = 0` along
/// `direction`, from the Jacobian column `jac` of the outputs along it (docs/generator.md). To
/// first order: `d(dx)/dt = dv`, `d(dv)/dt = xdd`, `d(eta)/dt = Omega + dOmega - Omega x eta /
/// 2`, `d(dOmega)/dt = Omega_dot`, `d(xi)/dt = omega + domega`, and `d(domega)/dt = exp(-xi)
/// omega_dot + (d/dt exp(-xi)) omega` in the basis.
#[allow(clippy::too_many_arguments)]
fn linearization_column(
    n: usize,
    state: &State<Sym>,
    acc: &model::Accel<Sym>,
    bases: &[(V3<Sym>, V3<Sym>)],
    jac: &[Sym],
    direction: &Direction,
    fault: Fault,
) -> Vec<Sym> {
    let mut a = vec![Sym::zero(); tangent_dim(n)];
    let (xi0, dw0) = (12, 12 + 2 * n);
    let half = Sym::from_f64(0.5);
    a[0..3].copy_from_slice(&direction.dv);
    a[3..6].copy_from_slice(&jac[0..3]);
    let transport = match fault {
        Fault::WrongChartTerm => Sym::one(),
        Fault::ChartFactorOff => Sym::from_f64(0.5 * (1.0 + 1e-4)),
        _ => half,
    };
    let spin = la::cross(state.omega_body, direction.eta);
    for r in 0..3 {
        a[6 + r] = direction.domega_body[r] - transport * spin[r];
    }
    a[9..12].copy_from_slice(&jac[3..6]);
    for (i, &(b1, b2)) in bases.iter().enumerate() {
        a[xi0 + 2 * i..xi0 + 2 * i + 2].copy_from_slice(&direction.link_rate[i]);
        let (wi, bk) = (state.omega[i], direction.swing[i]);
        let transport = la::cross(bk, acc.omega_dot[i]);
        let spin = la::scale(half, la::cross(wi, la::cross(bk, wi)));
        let moved = la::add(transport, spin);
        for (p, bp) in [b1, b2].into_iter().enumerate() {
            let rate = la::dot(bp, [0, 1, 2].map(|k| jac[6 + 3 * i + k]));
            a[dw0 + 2 * i + p] = rate - la::dot(bp, moved);
        }
    }
    a
}

/// Assembles `(A, B)` column by column ([`linearization_column`]).
fn linearization(
    n: usize,
    state: &State<Sym>,
    acc: &model::Accel<Sym>,
    bases: &[(V3<Sym>, V3<Sym>)],
    jac_state: &Matrix,
    jac_input: &Matrix,
    fault: Fault,
) -> (Matrix, Matrix) {
    let column = |jac: &Matrix, c: usize, direction: Direction| -> Vec<ExprId> {
        let j: Vec<Sym> = jac.iter().map(|r| Sym(r[c])).collect();
        linearization_column(n, state, acc, bases, &j, &direction, fault)
            .into_iter()
            .map(|s| s.id())
            .collect()
    };
    let dim = tangent_dim(n);
    let a: Vec<Vec<ExprId>> = (0..dim)
        .map(|c| column(jac_state, c, Direction::unit(c, n, bases)))
        .collect();
    let b: Vec<Vec<ExprId>> = (0..4)
        .map(|c| column(jac_input, c, Direction::zero(n)))
        .collect();
    (transpose(&a, dim), transpose(&b, dim))
}

/// Tangent and output dimensions for `n` links.
pub fn dims(n: usize) -> (usize, usize) {
    (tangent_dim(n), accel_dim(n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Node;

    /// Symbol values for the flat `params`, `state` and `input` of `t`.
    fn values(t: &Traced, flat: [&[f64]; 3]) -> Vec<f64> {
        let mut v = vec![0.0; t.graph.symbols().len()];
        for (ids, given) in t.inputs.iter().zip(flat) {
            for (id, x) in ids.iter().zip(given) {
                if let Node::Symbol(k) = t.graph.node(*id) {
                    v[k as usize] = *x;
                }
            }
        }
        v
    }

    #[test]
    fn paired_columns_evaluate_to_their_two_columns() {
        for n in [1, 2, 5] {
            let t = trace(n, None);
            let mut params = vec![0.6, 0.01, 0.0, 0.0, 0.0, 0.012, 0.0, 0.0, 0.0, 0.02, 9.81];
            params.extend((0..n).map(|i| 0.1 + 0.02 * i as f64));
            params.extend((0..n).map(|i| 0.2 + 0.05 * i as f64));
            let (c, s) = (0.3f64.cos(), 0.3f64.sin());
            let mut state = vec![0.1, -0.2, 0.3, 0.5, 0.1, -0.4];
            state.extend([c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0, 0.2, -0.7, 0.4]);
            let qs: Vec<[f64; 3]> = (0..n)
                .map(|i| {
                    let (a, b) = (0.4 + 0.5 * i as f64, 2.5 - 1.1 * i as f64);
                    // Both hemispheres: the basis is piecewise.
                    let z = if i % 2 == 0 { a.cos() } else { -a.cos() };
                    [a.sin() * b.cos(), a.sin() * b.sin(), z]
                })
                .collect();
            let ws: Vec<[f64; 3]> = qs
                .iter()
                .enumerate()
                .map(|(i, q)| la::cross(*q, [0.3, -0.8 + 0.1 * i as f64, 0.5]))
                .collect();
            state.extend(qs.iter().flatten());
            state.extend(ws.iter().flatten());
            let mut v = values(&t, [&params, &state, &[7.0, 0.01, -0.02, 0.03]]);
            let g = &t.graph;
            assert_eq!(t.jac_pairs.len(), 2 * n);
            for p in &t.jac_pairs {
                for lane in 0..2 {
                    let seeds: Vec<ExprId> = p.seeds.iter().map(|(_, l)| l[lane]).collect();
                    for ((sym, _), x) in p.seeds.iter().zip(g.eval(&seeds, &v)) {
                        if let Node::Symbol(k) = g.node(*sym) {
                            v[k as usize] = x;
                        }
                    }
                    for (matrix, rows) in [(&t.jac_state, &p.rows), (&t.a, &p.lin_rows)] {
                        let column: Vec<ExprId> =
                            matrix.iter().map(|r| r[p.column + lane]).collect();
                        let (want, got) = (g.eval(&column, &v), g.eval(rows, &v));
                        assert_eq!(want.len(), got.len());
                        for (r, (w, x)) in want.iter().zip(&got).enumerate() {
                            let tol = 1e-12 * (1.0 + w.abs());
                            assert!(
                                (w - x).abs() <= tol,
                                "n = {n}, column {}, row {r}: {w} against {x}",
                                p.column + lane
                            );
                        }
                    }
                }
            }
        }
    }
}
