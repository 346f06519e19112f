//! The built-in declarations: the types of every module and the functions traced by
//! [`crate::system`] (forward dynamics, Jacobians, linearization, controller, flat map, tracking
//! controller). `payload_state` and `step` are declared through [`crate::declare`], as a user's
//! functions are ([`crate::declared`]).

use super::{
    Arg, Delivery, Dim, Field, FunctionSpec, Order, Paired, Record, Slice, Slicing, Status,
    Tangent, Ty, TypeSpec, Variant,
};

fn v3() -> Ty {
    Ty::array(&[Dim::Fixed(3)])
}

fn m3() -> Ty {
    Ty::array(&[Dim::Fixed(3), Dim::Fixed(3)])
}

fn per_link(inner: &[Dim]) -> Ty {
    let mut dims = vec![Dim::Links];
    dims.extend_from_slice(inner);
    Ty::array(&dims)
}

fn record(name: &str, doc: &str, arg: &str, slicing: Slicing, fields: Vec<Field>) -> Record {
    Record {
        name: name.to_string(),
        doc: doc.to_string(),
        fields,
        zero: None,
        to_array: None,
        slicing,
        arg: arg.to_string(),
        tangent: Tangent::None,
    }
}

fn whole(name: &str, len_fn: &str, doc: &str) -> Slicing {
    Slicing::Whole(Slice::with_len(name, len_fn, doc))
}

fn variant(name: &str, code: u32, doc: &str) -> Variant {
    Variant {
        name: name.to_string(),
        doc: doc.to_string(),
        code,
        payload: None,
        error: None,
    }
}

/// The records and statuses of every module, in the order a module defines them.
pub fn types() -> Vec<TypeSpec> {
    let state = Record {
        tangent: Tangent::State,
        zero: Some("All zeros (a starting value of a buffer; not a state on the manifold).".into()),
        ..record(
            "State",
            "State: position, velocity, attitude, body rate, link directions and link rates.",
            "s",
            whole(
                "state",
                "state_len",
                "x(3), v(3), R (3x3, row-major), Omega(3), q_1..q_n (3 each), omega_1..omega_n (3 each)",
            ),
            vec![
                Field::new("x", v3(), "Quadrotor position `x` (inertial, `e3` down)."),
                Field::new("v", v3(), "Quadrotor velocity `v`."),
                Field::new("r", m3(), "Attitude `R` (body to inertial), rows."),
                Field::new("omega_body", v3(), "Body angular velocity `Omega`."),
                Field::new(
                    "q",
                    per_link(&[Dim::Fixed(3)]),
                    "Unit link directions `q_i`, from the quadrotor toward the payload.",
                ),
                Field::new(
                    "omega",
                    per_link(&[Dim::Fixed(3)]),
                    "Link angular velocities `omega_i` (inertial), perpendicular to `q_i`.",
                ),
            ],
        )
    };
    let input = Record {
        tangent: Tangent::Euclidean,
        ..record(
            "Input",
            "Control input.",
            "u",
            whole(
                "input",
                "input_len",
                "f, M(3) (thrust magnitude, body moment)",
            ),
            vec![
                Field::new(
                    "f",
                    Ty::Real,
                    "Total thrust magnitude `f`; the force on the quadrotor is `-f R e3`.",
                ),
                Field::new("moment", v3(), "Moment `M` in the body frame."),
            ],
        )
    };
    let accel = Record {
        zero: Some("All zeros (the starting value `Model::forward_dynamics` fills in).".into()),
        to_array: Some((
            "The outputs as one array: `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..n]`,\n\
             the row order of [`Jacobians`]."
                .into(),
            "ACCEL_DIM".into(),
        )),
        ..record(
            "Accel",
            "Forward-dynamics outputs.",
            "a",
            whole(
                "accel",
                "accel_len",
                "xdd(3), Omega_dot(3), omega_dot_1..n (3 each), qdd_1..n (3 each), T_1..n (link \
                 tensions, positive when pulling)",
            ),
            vec![
                Field::new("xdd", v3(), "Quadrotor acceleration `x_ddot`."),
                Field::new(
                    "omega_dot_body",
                    v3(),
                    "Body angular acceleration `Omega_dot`, eq. (Wdot).",
                ),
                Field::new(
                    "omega_dot",
                    per_link(&[Dim::Fixed(3)]),
                    "Link angular accelerations `omega_dot_i` (perpendicular to `q_i`).",
                ),
                Field::new(
                    "qdd",
                    per_link(&[Dim::Fixed(3)]),
                    "Second derivatives `q_ddot_i`.",
                ),
                Field::new(
                    "tension",
                    per_link(&[]),
                    "Link tensions `T_i`, positive when the link pulls its ends together.",
                ),
            ],
        )
    };
    let jacobians = Record {
        zero: Some(
            "All zeros: the starting value of a buffer for [`Model::jacobians_nonzeros`], which\n\
             writes only the entries that are not zero at every state."
                .into(),
        ),
        ..record(
            "Jacobians",
            "Jacobians of the outputs: rows as in [`Accel::to_array`]; columns the state tangent\n\
             coordinates `[dx, dv, eta, dOmega, xi_1..xi_n, domega_1..domega_n]` and the input `[df, dM]`.",
            "jac",
            Slicing::PerField(vec![
                Slice::named(
                    "jac_state",
                    "d accel / d state tangent (ACCEL_LEN x TANGENT_LEN, row-major)",
                ),
                Slice::named("jac_input", "d accel / d (f, M) (ACCEL_LEN x 4, row-major)"),
            ]),
            vec![
                Field::new(
                    "state",
                    Ty::array(&[Dim::AccelDim, Dim::StateDim]),
                    "`d(output) / d(state tangent)`.",
                ),
                Field::new(
                    "input",
                    Ty::array(&[Dim::AccelDim, Dim::InputDim]),
                    "`d(output) / d(f, M)`.",
                ),
            ],
        )
    };
    let linearization = Record {
        zero: Some("All zeros, a starting value for [`Model::linearize`].".into()),
        ..record(
            "Linearization",
            "Linearized state-error dynamics `A`, `B` in the tangent coordinates.",
            "lin",
            Slicing::PerField(vec![
                Slice::named(
                    "a",
                    "A of d(delta)/dt = A delta + B du (TANGENT_LEN x TANGENT_LEN, row-major)",
                ),
                Slice::named("b", "B (TANGENT_LEN x 4, row-major)"),
            ]),
            vec![
                Field::new(
                    "a",
                    Ty::array(&[Dim::StateDim, Dim::StateDim]),
                    "`d(delta_dot) / d(delta)`.",
                ),
                Field::new(
                    "b",
                    Ty::array(&[Dim::StateDim, Dim::InputDim]),
                    "`d(delta_dot) / d(f, M)`.",
                ),
            ],
        )
    };
    let gains = record(
        "Gains",
        "Controller gains, as in the paper's numerical example.",
        "gains",
        whole(
            "gains",
            "gains_len",
            "k_x, k_v, k_q_1..n, k_omega_1..n, k_R/eps^2, k_Omega/eps",
        ),
        vec![
            Field::new("k_x", Ty::Real, "Position gain `k_x`."),
            Field::new("k_v", Ty::Real, "Velocity gain `k_v`."),
            Field::new("k_q", per_link(&[]), "Link direction gains `k_q_i`."),
            Field::new("k_omega", per_link(&[]), "Link rate gains `k_omega_i`."),
            Field::new("k_r", Ty::Real, "Attitude gain `k_R / eps^2`."),
            Field::new("k_omega_body", Ty::Real, "Body-rate gain `k_Omega / eps`."),
        ],
    );
    let target = record(
        "Target",
        "The set point of the controller.",
        "target",
        whole("target", "target_len", "x_d(3), b1d(3)"),
        vec![
            Field::new("x_d", v3(), "Desired quadrotor position `x_d`."),
            Field::new(
                "b1d",
                v3(),
                "Desired heading `b1d` (unit; projected onto the plane normal to `b3c`).",
            ),
        ],
    );
    let control_status = Status {
        name: "ControlStatus".into(),
        doc: "Whether the commanded attitude was defined.".into(),
        variants: vec![
            variant("Ok", 0, "Normal operation."),
            variant(
                "ThrustDegenerate",
                1,
                "`|A|` below `1e-6 M00 g` (or zero): attitude held (`R_c = R`), body rate damped.",
            ),
            variant(
                "HeadingDegenerate",
                2,
                "`b1d` along `b3c` (`|b3c x b1d| < 1e-6 |b1d|`, or zero), the flat map's floor: attitude held, body rate damped.",
            ),
        ],
        error: false,
    };
    let control = record(
        "Control",
        "Controller outputs and the intermediate values of Section IV.",
        "c",
        whole(
            "control",
            "control_len",
            "f, M(3), status (0 ok, 1 thrust, 2 heading degenerate), A(3), A_dot(3), A_ddot(3), \
             R_c (9, row-major), Omega_c(3), Omega_c_dot(3), e_R(3), e_Omega(3)",
        ),
        vec![
            Field::new("f", Ty::Real, "Thrust magnitude `f = -A . R e3`, eq. (fi)."),
            Field::new("moment", v3(), "Moment `M`, eq. (Mi)."),
            Field::new(
                "status",
                Ty::Status("ControlStatus".into()),
                "Whether the commanded attitude was defined (else a safe fallback is returned).",
            ),
            Field::new("a", v3(), "Ideal force `A`, eq. (A) with corrected signs."),
            Field::new("a_dot", v3(), "`A_dot` along the closed-loop flow."),
            Field::new("a_ddot", v3(), "`A_ddot` along the closed-loop flow."),
            Field::new("r_c", m3(), "Commanded attitude `R_c`, rows."),
            Field::new(
                "omega_body_c",
                v3(),
                "Commanded angular velocity `Omega_c = vee(R_c^T R_c_dot)`.",
            ),
            Field::new("omega_body_c_dot", v3(), "Its time derivative."),
            Field::new("e_r", v3(), "Attitude error `e_R`."),
            Field::new("e_omega_body", v3(), "Angular velocity error `e_Omega`."),
        ],
    );
    let flat_input = record(
        "FlatInput",
        "What the flat map reads: the payload position's derivatives and the heading's\n\
         (raw derivatives, not Taylor coefficients).",
        "jets",
        Slicing::PerField(vec![
            Slice {
                len_const: "PAYLOAD_LEN".into(),
                ..Slice::with_len(
                    "payload",
                    "payload_jets_len",
                    "x_n, x_n', ..., x_n^(2n+4) (3 each), the payload position's raw derivatives",
                )
            },
            Slice::named("b1d", "b1d, b1d', b1d'' (heading)"),
        ]),
        vec![
            Field::new(
                "payload",
                Ty::array(&[Dim::Jets, Dim::Fixed(3)]),
                "`x_n, x_n', ..., x_n^(2n+4)`: the payload (the last point mass).",
            ),
            Field::new(
                "b1d",
                Ty::array(&[Dim::Fixed(3), Dim::Fixed(3)]),
                "`b1d, b1d', b1d''`: the desired heading (any length but zero, not along `b3`).",
            ),
        ],
    );
    let reference = record(
        "Reference",
        "What the tracking controller follows: the quadrotor position's derivatives `0..3`,\n\
         the link directions' `0..3`, the ideal force `A = -f R e3`'s `0..2` and the\n\
         heading's `0..2` (raw derivatives; [`Model::flat_map`] computes them).",
        "reference",
        whole(
            "reference",
            "reference_len",
            "x jets 0..3 (12), q_i jets 0..3 (12 each, link-major), A = -f R e3 jets 0..2 (9), \
             b1d jets 0..2 (9)",
        ),
        vec![
            Field::new(
                "x",
                Ty::array(&[Dim::Fixed(4), Dim::Fixed(3)]),
                "`x, x', x'', x'''` of the quadrotor.",
            ),
            Field::new(
                "q",
                per_link(&[Dim::Fixed(4), Dim::Fixed(3)]),
                "Per link, `q_i, q_i', q_i'', q_i'''`.",
            ),
            Field::new(
                "a",
                Ty::array(&[Dim::Fixed(3), Dim::Fixed(3)]),
                "`A, A', A''`, `A = -f R e3` the force of the thrust.",
            ),
            Field::new(
                "b1d",
                Ty::array(&[Dim::Fixed(3), Dim::Fixed(3)]),
                "`b1d, b1d', b1d''`.",
            ),
        ],
    );
    let flat = record(
        "Flat",
        "The flat map's outputs.",
        "flat",
        whole(
            "out",
            "flat_map_len",
            "status (0 ok, 1 thrust, 2 heading, 3 + i link i slack), state (as above), f, M(3), \
             T_1..n, Omega_dot(3), and from index 26 + 7n the reference",
        ),
        vec![
            Field::new("state", Ty::record("State"), "The state on the trajectory."),
            Field::new(
                "input",
                Ty::record("Input"),
                "The inputs that keep it there: `f = |W|`, `M = J Omega_dot + Omega x J Omega`.",
            ),
            Field::new("tension", per_link(&[]), "Link tensions `T_i = |F_i|`."),
            Field::new("omega_dot_body", v3(), "`Omega_dot = vee(R^T R'')`."),
            Field::new(
                "reference",
                Ty::record("Reference"),
                "The reference of [`Model::track`].",
            ),
        ],
    );
    let flat_error = Status {
        name: "FlatMapError".into(),
        doc: "Why the trajectory has no flat state (thresholds relative to the weight carried)."
            .into(),
        variants: vec![
            Variant {
                payload: Some(("link".into(), "The link, 0-based.".into())),
                error: Some(("Slack".into(), "QUADCABLE_ERR_SLACK_LINK".into())),
                ..variant(
                    "Slack",
                    3,
                    "Link `link` (0-based) would be slack: `|F_i| < 1e-6 (sum_{j>=i} m_j) g`.",
                )
            },
            Variant {
                error: Some((
                    "ThrustDegenerate".into(),
                    "QUADCABLE_ERR_THRUST_DEGENERATE".into(),
                )),
                ..variant(
                    "ThrustDegenerate",
                    1,
                    "The thrust vanishes: `|W| < 1e-6 (m + sum m_i) g`.",
                )
            },
            Variant {
                error: Some((
                    "HeadingDegenerate".into(),
                    "QUADCABLE_ERR_HEADING_DEGENERATE".into(),
                )),
                ..variant(
                    "HeadingDegenerate",
                    2,
                    "The heading is along `b3` (or zero): `|b3 x b1d| < 1e-6 |b1d|`.",
                )
            },
        ],
        error: true,
    };
    let params = record(
        "Params",
        "Physical parameters of the quadrotor and the cable (SI units).",
        "p",
        whole(
            "params",
            "params_len",
            "m, J (3x3, row-major, body frame), g, m_1..m_n (link point masses, m_n the payload), \
             l_1..l_n (link lengths)",
        ),
        vec![
            Field::new("m", Ty::Real, "Quadrotor mass `m`."),
            Field::new(
                "j",
                m3(),
                "Quadrotor inertia `J` in the body frame, rows; symmetric positive definite.",
            ),
            Field::new(
                "g",
                Ty::Real,
                "Gravity acceleration along `+e3` (down), not negative.",
            ),
            Field::new(
                "mi",
                per_link(&[]),
                "Link point masses `m_i`; `m_n` is the payload.",
            ),
            Field::new("li", per_link(&[]), "Link lengths `l_i`."),
        ],
    );
    vec![
        TypeSpec::Record(params),
        TypeSpec::Record(state),
        TypeSpec::Record(input),
        TypeSpec::Record(accel),
        TypeSpec::Record(jacobians),
        TypeSpec::Record(linearization),
        TypeSpec::Record(gains),
        TypeSpec::Record(target),
        TypeSpec::Status(control_status),
        TypeSpec::Record(control),
        TypeSpec::Record(flat_input),
        TypeSpec::Record(reference),
        TypeSpec::Record(flat),
        TypeSpec::Status(flat_error),
    ]
}

/// `jacobians` in its rolled form ([`crate::budget::Rolling`]): the forward dynamics once, then a
/// loop over the columns, each one derivative along its unit direction; no `jacobians_nonzeros`.
pub(crate) fn roll_jacobians(f: &mut FunctionSpec) {
    f.delivery = Delivery::Directional;
    f.paired = None;
    f.order = Order::ColumnMajor;
    f.doc = "Jacobians of the forward-dynamics outputs (rows as in [`Accel::to_array`])\n\
             with respect to the state tangent coordinates and the input, rolled (this module\n\
             has more links than an unrolled body builds within budget): the forward dynamics\n\
             once, then one derivative per column along its unit direction. Every entry of\n\
             `out` is overwritten."
        .into();
}

/// `linearize` in its rolled form ([`crate::budget::Rolling`]): the forward dynamics once, then a
/// loop over the columns of `[A B]`, each the pulled-back field's derivative along its unit
/// direction.
pub(crate) fn roll_linearize(f: &mut FunctionSpec) {
    f.delivery = Delivery::Directional;
    f.paired = None;
    f.order = Order::ColumnMajor;
    f.doc = "Linearized state-error dynamics `d(delta)/dt = A delta + B du` in the tangent\n\
             coordinates (see the file header), rolled (this module has more links than an\n\
             unrolled body builds within budget): the forward dynamics once, then one column\n\
             of `[A B]` per unit direction. Every entry of `out` is overwritten."
        .into();
}

/// `step` or `step_jacobian` in the rolled form ([`crate::budget::Rolling`]): the runtime's
/// RKMK4 over links, the forward dynamics called at each stage (on dual numbers, once per
/// column, for the Jacobian).
pub(crate) fn roll_step(f: &mut FunctionSpec) {
    f.order = Order::StageLoops;
    let how = if f.delivery == Delivery::Directional {
        "per column, the step on dual numbers along the column's unit direction, each stage\n\
         calling the forward dynamics' derivative along the stage's direction"
    } else {
        "the stages' loops over links, each stage calling [`Model::forward_dynamics`], the\n\
         same operations in the same order as the unrolled step"
    };
    f.doc = format!(
        "{}\n\nRolled (this module has more links than an unrolled step builds within budget):\n\
         {how}.",
        f.doc
    );
}

/// `flat_map` in its rolled form ([`crate::budget::Rolling`]): the runtime's loops over links and
/// jet orders, the same operations as the unrolled jets.
pub(crate) fn roll_flat_map(f: &mut FunctionSpec) {
    f.order = Order::JetLoops;
    f.doc = format!(
        "{}\n\nRolled (this module has more links than an unrolled flat map builds within\n\
         budget): loops over the links and the jet orders, the same operations in the same\n\
         order as the unrolled jets.",
        f.doc
    );
}

fn function(name: &str, summary: &str, doc: &str, args: &[&str], output: &str) -> FunctionSpec {
    FunctionSpec {
        name: name.to_string(),
        summary: summary.to_string(),
        doc: doc.to_string(),
        args: args.iter().map(|a| Arg::record(a)).collect(),
        output: output.to_string(),
        delivery: Delivery::Literal,
        status: None,
        order: Order::Trace,
        paired: None,
        forms: super::Forms::DEFAULT,
    }
}

/// The functions [`crate::system`] traces, in the order a module lists them.
pub fn functions() -> Vec<FunctionSpec> {
    vec![
        FunctionSpec {
            delivery: Delivery::Value,
            order: Order::Latency(2),
            forms: super::Forms {
                batch: true,
                ..super::Forms::DEFAULT
            },
            ..function(
                "forward_dynamics",
                "Forward dynamics: accelerations and link tensions",
                "Forward dynamics: accelerations and link tensions at state `s` under input `u`\n\
                 (O(n) tension formulation, an unrolled tridiagonal solve).",
                &["State", "Input"],
                "Accel",
            )
        },
        FunctionSpec {
            delivery: Delivery::Nonzeros(
                "[`Model::jacobians`] writing only the structural nonzeros, as sparse\n\
                 outputs do: the entries zero at every state (the `dx` and `dv` columns,\n\
                 most of the `dOmega` and `dM` ones) are left as they are, so `out` must\n\
                 start as [`Jacobians::ZERO`] or hold an earlier result of this module."
                    .into(),
            ),
            order: Order::ColumnPairs,
            paired: Some(Paired::Jacobians),
            ..function(
                "jacobians",
                "Jacobians of the forward-dynamics outputs along the state tangent and the input",
                "Jacobians of the forward-dynamics outputs (rows as in [`Accel::to_array`])\n\
                 with respect to the state tangent coordinates and the input. Every entry\n\
                 of `out` is overwritten.",
                &["State", "Input"],
                "Jacobians",
            )
        },
        FunctionSpec {
            delivery: Delivery::Buffer,
            order: Order::ColumnMajor,
            paired: Some(Paired::Linearization),
            ..function(
                "linearize",
                "Linearized state-error dynamics A, B in the tangent coordinates",
                "Linearized state-error dynamics `d(delta)/dt = A delta + B du` in the tangent\n\
                 coordinates (see the file header); at the hanging equilibrium this is the\n\
                 paper's Proposition 2 extended by the attitude states.",
                &["State", "Input"],
                "Linearization",
            )
        },
        function(
            "control",
            "The geometric controller about a set point",
            "The geometric controller of Section IV (signs corrected, link feedback along\n\
             the deflection; docs/paper-notes.md), with `Omega_c` and `Omega_c_dot` exact:\n\
             `A_dot`, `A_ddot` are Lie derivatives along the closed-loop flow.",
            &["Gains", "Target", "State"],
            "Control",
        ),
        FunctionSpec {
            status: Some((
                "FlatMapError".into(),
                "[`Model::flat_map`] with the values even when a check fails: a failed norm is\n\
                 replaced by 1 in every denominator, so no division makes them non-finite, but\n\
                 they are meaningless and the jets past a failed check may overflow (seen in\n\
                 `f32` at 23 links). Taylor-mode jets, each quantity to the order it needs\n\
                 (docs/generator.md)."
                    .into(),
            )),
            ..function(
                "flat_map",
                "The flat map: state, inputs, tensions and tracking reference from the payload's jets",
                "The flat map (docs/trajectory-json.md): the state on the trajectory, the inputs,\n\
                 the tensions and the tracking controller's reference from the payload's jets and\n\
                 the heading's; an error for a slack link, a vanishing thrust or a heading along\n\
                 `b3` (checked in that order, the link with the largest index first).",
                &["FlatInput"],
                "Flat",
            )
        },
        function(
            "track",
            "The tracking controller about a reference (the flat map's)",
            "The tracking controller: [`Model::control`]'s law about a moving reference\n\
             (`e_x = x - ref.x[0]`, `e_v = v - ref.x[1]`, link errors against `ref.q`,\n\
             `A = ref.a[0] - k_x e_x - k_v e_v + sum_i k_q_i P (q_i - ref.q_i) +\n\
             k_omega_i P (q_i' - ref.q_i')`, `P = I - e3 e3^T`), its derivatives total: along\n\
             the closed-loop flow and the reference's. On the trajectory\n\
             ([`Model::flat_map`]) it returns the flat inputs; about a hover reference it is\n\
             [`Model::control`].",
            &["Gains", "Reference", "State"],
            "Control",
        ),
    ]
}
