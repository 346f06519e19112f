//! The closed loop: dynamics and controller evaluated at a time and a state, through the
//! generated code's slice entry points (what firmware runs) or through the reference model and the
//! reference controller of `quadcable-verify`. A tracking scenario adds a payload trajectory:
//! the tracking controller reads the flat map's reference at each evaluation, the set-point
//! controllers chase the moving point `x_n(t) - L e3` (no feed-forward).

use nalgebra::{Matrix3, Vector3};
use quadcable_generated::{accel_len, AVAILABLE_LINKS, CONTROL_LEN};
use quadcable_verify::case::{accel_from_slice, slice_input, slice_params, slice_state};
use quadcable_verify::control::{self as refctl, flat_gains};
use quadcable_verify::linear::{AttitudeGains, Gains, LinkFeedback};
use quadcable_verify::trajectory::{Heading, Trajectory};
use quadcable_verify::{dense, Accel, Input, Params, State};

use crate::baseline;
use crate::command::{Command, CommandStatus};
use crate::flat::flat_point_with;
use crate::functions::{Functions, Generated};

/// Which implementation evaluates the dynamics and the proposed controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Implementation {
    /// The generated, link-count-specialised code through `forward_dynamics_slice` and
    /// `control_slice`.
    #[default]
    Generated,
    /// The reference model (dense eq. (ELwm)) and the reference controllers (numerical
    /// feed-forward; for tracking, `quadcable_verify::tracking` fed by the independent flat map
    /// `quadcable_verify::flat`); slow, for cross-checks.
    Reference,
}

impl Implementation {
    /// The name used in scenario files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Implementation::Generated => "generated",
            Implementation::Reference => "reference",
        }
    }

    /// Parses a name of [`Implementation::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "generated" => Some(Implementation::Generated),
            "reference" => Some(Implementation::Reference),
            _ => None,
        }
    }
}

/// Which controller closes the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Controller {
    /// The paper's controller (Section IV, signs corrected, deflection link feedback, exact
    /// feed-forward).
    #[default]
    Proposed,
    /// The payload-blind geometric SE(3) controller with the total mass ([`crate::baseline`]).
    Baseline,
    /// No input at all (`f = 0`, `M = 0`): free motion, for conservation checks.
    ZeroInput,
    /// The generated tracking controller (`track_slice`) fed by the flat map of the payload
    /// trajectory at each evaluation (tracking scenarios only).
    Tracking,
}

impl Controller {
    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            Controller::Proposed => "proposed",
            Controller::Baseline => "baseline",
            Controller::ZeroInput => "zero_input",
            Controller::Tracking => "tracking",
        }
    }

    /// Parses a name of [`Controller::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "proposed" => Some(Controller::Proposed),
            "baseline" => Some(Controller::Baseline),
            "zero_input" => Some(Controller::ZeroInput),
            "tracking" => Some(Controller::Tracking),
            _ => None,
        }
    }
}

/// The closed-loop vector field at one state: accelerations (with tensions) and the command.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Forward-dynamics outputs under the command.
    pub accel: Accel,
    /// The controller output.
    pub command: Command,
}

/// Why the closed loop could not be evaluated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// No generated module for this number of links.
    #[error(
        "n = {n} links: no compiled module (available: {available}) and no other evaluator of \
         the generated functions; the reference (--impl reference) serves any n"
    )]
    UnsupportedLinks {
        /// Requested link count.
        n: usize,
        /// The available ones, as text.
        available: String,
    },
    /// The generated code refused its arguments.
    #[error("generated code: {0}")]
    Flat(String),
    /// The reference model failed.
    #[error("reference model: {0}")]
    Model(String),
    /// The reference controller failed.
    #[error("reference controller: {0}")]
    Control(String),
    /// A non-finite value came out.
    #[error(
        "the {what} overflow f64 at the state with {state}: the state is too large to \
         evaluate (the run diverged: a shorter step or gentler gains; or an extreme initial \
         state)"
    )]
    NonFinite {
        /// What: `accelerations`, `command`.
        what: &'static str,
        /// The sizes of the state, as text.
        state: String,
    },
    /// The flat map of the payload trajectory has no flat state at this time.
    #[error("flat map at t = {} s: {failure}", quadcable_verify::case::Num(*t))]
    FlatMap {
        /// Time (s).
        t: f64,
        /// Why.
        failure: crate::flat::FlatFailure,
    },
    /// The tracking controller without a trajectory.
    #[error("the tracking controller {0}")]
    Tracking(&'static str),
}

/// The links of the flat state at one time of a payload trajectory: what a tracking run's
/// `e_q`, `e_omega` measure against.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatLinks {
    /// Link directions `q_i(t)`.
    pub q: Vec<Vector3<f64>>,
    /// Link angular velocities `omega_i(t)`.
    pub omega: Vec<Vector3<f64>>,
}

/// The moving reference of a tracking scenario: the payload trajectory and the heading.
#[derive(Clone, Debug, PartialEq)]
pub struct Tracking {
    /// Payload trajectory `x_n(t)`, resolved for the scenario's `n`.
    pub trajectory: Trajectory,
    /// Heading `b1d(t)`.
    pub heading: Heading,
}

impl Tracking {
    /// The payload reference `x_n(t)`.
    pub fn payload(&self, t: f64) -> Vector3<f64> {
        Vector3::from(self.trajectory.derivatives(t, 0)[0])
    }

    /// The heading `b1d(t)`, a unit vector.
    pub fn b1d(&self, t: f64) -> Vector3<f64> {
        let b = Vector3::from(self.heading.derivatives(t, 0)[0]);
        let norm = b.norm();
        if norm > 0.0 {
            b / norm
        } else {
            b
        }
    }
}

fn unsupported(n: usize) -> EvalError {
    EvalError::UnsupportedLinks {
        n,
        available: AVAILABLE_LINKS
            .iter()
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A closed loop: model parameters, controller, set point and the implementation.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    params: Params,
    slice_params: Vec<f64>,
    gains: Gains,
    attitude: AttitudeGains,
    flat_gains: Vec<f64>,
    x_d: Vector3<f64>,
    b1d: Vector3<f64>,
    flat_target: [f64; 6],
    implementation: Implementation,
    controller: Controller,
    tracking: Option<Tracking>,
    cable_length: f64,
    control_period: Option<f64>,
    functions: Functions,
    allow_compression: bool,
}

impl ClosedLoop {
    /// Builds a closed loop; `b1d` should be a unit vector. Fails for a generated implementation
    /// without a compiled module for `n` links ([`ClosedLoop::with_functions`] gives another
    /// evaluator).
    pub fn new(
        params: &Params,
        gains: &Gains,
        attitude: &AttitudeGains,
        x_d: Vector3<f64>,
        b1d: Vector3<f64>,
        implementation: Implementation,
        controller: Controller,
    ) -> Result<Self, EvalError> {
        let functions = Functions::compiled(params.links());
        Self::unchecked(
            params,
            gains,
            attitude,
            x_d,
            b1d,
            implementation,
            controller,
        )
        .with_functions(functions)
    }

    /// Who evaluates the generated functions (the compiled module by default). Fails for a
    /// generated implementation when nobody does, or for another link count.
    pub fn with_functions(mut self, functions: Functions) -> Result<Self, EvalError> {
        let n = self.params.links();
        if functions.links() != n
            || self.implementation == Implementation::Generated && functions.get().is_none()
        {
            return Err(unsupported(n));
        }
        self.functions = functions;
        Ok(self)
    }

    /// [`ClosedLoop::new`] without its check: the caller sets the functions.
    pub(crate) fn unchecked(
        params: &Params,
        gains: &Gains,
        attitude: &AttitudeGains,
        x_d: Vector3<f64>,
        b1d: Vector3<f64>,
        implementation: Implementation,
        controller: Controller,
    ) -> Self {
        ClosedLoop {
            params: params.clone(),
            slice_params: slice_params(params),
            gains: gains.clone(),
            attitude: *attitude,
            flat_gains: flat_gains(gains, attitude),
            x_d,
            b1d,
            flat_target: [x_d[0], x_d[1], x_d[2], b1d[0], b1d[1], b1d[2]],
            implementation,
            controller,
            tracking: None,
            cable_length: params.li.iter().sum(),
            control_period: None,
            functions: Functions::compiled(params.links()),
            allow_compression: true,
        }
    }

    /// Whether the links may carry compression (rigid rods, the model's equations; the
    /// default), or not (a cable: a run stops where a tension goes negative).
    pub fn allowing_compression(mut self, allow: bool) -> Self {
        self.allow_compression = allow;
        self
    }

    /// Whether the links may carry compression ([`ClosedLoop::allowing_compression`]).
    pub fn allows_compression(&self) -> bool {
        self.allow_compression
    }

    /// The generated functions, or the error that there are none.
    fn generated(&self) -> Result<&dyn Generated, EvalError> {
        self.functions
            .get()
            .ok_or_else(|| unsupported(self.params.links()))
    }

    /// Who evaluates the generated functions.
    pub fn functions(&self) -> &Functions {
        &self.functions
    }

    /// Holds `(f, M)` over periods of `period` s (zero-order hold), or not (`None`).
    pub fn with_control_period(mut self, period: Option<f64>) -> Self {
        self.control_period = period;
        self
    }

    /// The zero-order hold period, if any.
    pub fn control_period(&self) -> Option<f64> {
        self.control_period
    }

    /// Adds the moving reference of a tracking scenario. The tracking controller needs one;
    /// the set-point controllers then chase `x_n(t) - L e3` (`L = sum l_i`, `e3` down: the
    /// quadrotor hangs above the payload) with `b1d(t)`.
    pub fn with_tracking(mut self, tracking: Tracking) -> Result<Self, EvalError> {
        self.tracking = Some(tracking);
        Ok(self)
    }

    /// The moving reference, if any.
    pub fn tracking(&self) -> Option<&Tracking> {
        self.tracking.as_ref()
    }

    /// The set point `(x_d, b1d)` at `t`: fixed, or the chased point of a tracking scenario.
    fn target_at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        match &self.tracking {
            Some(tr) => (tr.payload(t) - self.cable_length * Vector3::z(), tr.b1d(t)),
            None => (self.x_d, self.b1d),
        }
    }

    /// Where the controller wants the quadrotor at `t`: the set point, or for the tracking
    /// controller the flat map's quadrotor position `x_0(t)`.
    pub fn x_d_at(&self, t: f64) -> Result<Vector3<f64>, EvalError> {
        match (&self.tracking, self.controller, self.implementation) {
            (Some(tr), Controller::Tracking, Implementation::Generated) => {
                Ok(self.flat_at(tr, t)?.state.x)
            }
            (Some(tr), Controller::Tracking, Implementation::Reference) => {
                Ok(self.independent_flat_at(tr, t)?.state.x)
            }
            _ => Ok(self.target_at(t).0),
        }
    }

    /// The flat state's links at `t` of a tracking scenario; `None` without a payload
    /// trajectory.
    pub fn flat_links_at(&self, t: f64) -> Result<Option<FlatLinks>, EvalError> {
        match &self.tracking {
            Some(tr) => {
                let p = self.flat_at(tr, t)?;
                Ok(Some(FlatLinks {
                    q: p.state.q,
                    omega: p.state.omega,
                }))
            }
            None => Ok(None),
        }
    }

    /// The independent flat map of `quadcable_verify::flat` at `t` (the reference
    /// implementation's).
    fn independent_flat_at(
        &self,
        tr: &Tracking,
        t: f64,
    ) -> Result<quadcable_verify::flat::Flat, EvalError> {
        use crate::flat::FlatFailure;
        use quadcable_verify::flat::{flat_map, flat_order, SliceError as IndependentError};
        let jet: Vec<Vector3<f64>> = tr
            .trajectory
            .derivatives(t, flat_order(self.params.links()))
            .into_iter()
            .map(Vector3::from)
            .collect();
        let h = tr.heading.derivatives(t, 2);
        let b1d = [h[0], h[1], h[2]].map(Vector3::from);
        flat_map(&self.params, &jet, &b1d).map_err(|e| EvalError::FlatMap {
            t,
            failure: match e {
                IndependentError::Slack { link, .. } => FlatFailure::Slack { link: link + 1 },
                IndependentError::ThrustDegenerate(_) => FlatFailure::Thrust,
                IndependentError::HeadingDegenerate(_) => FlatFailure::Heading,
                other => FlatFailure::Evaluator(format!("independent flat map: {other}")),
            },
        })
    }

    fn flat_at(&self, tr: &Tracking, t: f64) -> Result<crate::flat::FlatPoint, EvalError> {
        flat_point_with(
            self.generated()?,
            self.params.links(),
            &self.slice_params,
            &tr.trajectory,
            &tr.heading,
            t,
        )
        .map_err(|failure| EvalError::FlatMap { t, failure })
    }

    /// Model parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The controller.
    pub fn controller(&self) -> Controller {
        self.controller
    }

    /// The implementation.
    pub fn implementation(&self) -> Implementation {
        self.implementation
    }

    /// The desired position `x_d`.
    pub fn x_d(&self) -> Vector3<f64> {
        self.x_d
    }

    /// Forward dynamics under input `u`.
    pub fn dynamics(&self, s: &State, u: &Input) -> Result<Accel, EvalError> {
        let n = self.params.links();
        match self.implementation {
            Implementation::Generated => {
                let mut out = vec![0.0; accel_len(n)];
                self.generated()?
                    .forward_dynamics(
                        &self.slice_params,
                        &slice_state(s),
                        &slice_input(u),
                        &mut out,
                    )
                    .map_err(EvalError::Flat)?;
                if out.iter().any(|v| !v.is_finite()) {
                    return Err(EvalError::NonFinite {
                        what: "accelerations",
                        state: sizes(s),
                    });
                }
                accel_from_slice(n, &out).ok_or(EvalError::Flat("output length".into()))
            }
            Implementation::Reference => dense::forward_dynamics(&self.params, s, u)
                .map_err(|e| EvalError::Model(e.to_string())),
        }
    }

    /// The controller's command at `s` and `t = 0`.
    pub fn control(&self, s: &State) -> Result<Command, EvalError> {
        self.control_at(0.0, s)
    }

    /// The controller's command at time `t` and state `s`.
    pub fn control_at(&self, t: f64, s: &State) -> Result<Command, EvalError> {
        let (x_d, b1d) = self.target_at(t);
        let c = match (self.controller, self.implementation) {
            (Controller::ZeroInput, _) => Command {
                f: 0.0,
                moment: Vector3::zeros(),
                a: Vector3::zeros(),
                r_c: s.r,
                omega_c: Vector3::zeros(),
                omega_c_dot: Vector3::zeros(),
                e_r: Vector3::zeros(),
                e_omega: s.omega_body,
                status: CommandStatus::Ok,
            },
            (Controller::Baseline, _) => {
                baseline::control(&self.params, &self.gains, &self.attitude, &x_d, &b1d, s)
            }
            (Controller::Proposed, Implementation::Generated) => {
                self.generated_control(s, &x_d, &b1d)?
            }
            (Controller::Tracking, Implementation::Generated) => self.tracking_control(t, s)?,
            (Controller::Tracking, Implementation::Reference) => self.reference_tracking(t, s)?,
            (Controller::Proposed, Implementation::Reference) => {
                let c = refctl::control(
                    &self.params,
                    &self.gains,
                    &self.attitude,
                    &x_d,
                    &b1d,
                    s,
                    LinkFeedback::ADOPTED,
                )
                .map_err(|e| EvalError::Control(e.to_string()))?;
                Command {
                    f: c.f,
                    moment: c.moment,
                    a: c.a,
                    r_c: c.r_c,
                    omega_c: c.omega_c,
                    omega_c_dot: c.omega_c_dot,
                    e_r: c.e_r,
                    e_omega: c.e_omega,
                    status: CommandStatus::Ok,
                }
            }
        };
        if !(c.f.is_finite() && c.moment.iter().all(|v| v.is_finite())) {
            return Err(EvalError::NonFinite {
                what: "command",
                state: sizes(s),
            });
        }
        Ok(c)
    }

    fn generated_control(
        &self,
        s: &State,
        x_d: &Vector3<f64>,
        b1d: &Vector3<f64>,
    ) -> Result<Command, EvalError> {
        let mut out = [0.0; CONTROL_LEN];
        let target = if self.tracking.is_some() {
            [x_d[0], x_d[1], x_d[2], b1d[0], b1d[1], b1d[2]]
        } else {
            self.flat_target
        };
        self.generated()?
            .control(
                &self.slice_params,
                &slice_state(s),
                &self.flat_gains,
                &target,
                &mut out,
            )
            .map_err(EvalError::Flat)?;
        Ok(decode_control(&out))
    }

    /// The generated tracking controller with the flat map's reference at `t`.
    fn tracking_control(&self, t: f64, s: &State) -> Result<Command, EvalError> {
        let tr = self
            .tracking
            .as_ref()
            .ok_or(EvalError::Tracking("needs a payload trajectory"))?;
        let reference = self.flat_at(tr, t)?.reference;
        let mut out = [0.0; CONTROL_LEN];
        self.generated()?
            .track(
                &self.slice_params,
                &slice_state(s),
                &self.flat_gains,
                &reference,
                &mut out,
            )
            .map_err(EvalError::Flat)?;
        Ok(decode_control(&out))
    }

    /// The reference tracking controller (`quadcable_verify::tracking`) with the independent
    /// flat map's reference at `t`.
    fn reference_tracking(&self, t: f64, s: &State) -> Result<Command, EvalError> {
        let tr = self
            .tracking
            .as_ref()
            .ok_or(EvalError::Tracking("needs a payload trajectory"))?;
        let flat = self.independent_flat_at(tr, t)?;
        let c = quadcable_verify::tracking::track(
            &self.params,
            &self.gains,
            &self.attitude,
            &flat.reference,
            s,
        )
        .map_err(|e| EvalError::Control(e.to_string()))?;
        Ok(Command {
            f: c.f,
            moment: c.moment,
            a: c.a,
            r_c: c.r_c,
            omega_c: c.omega_c,
            omega_c_dot: c.omega_c_dot,
            e_r: c.e_r,
            e_omega: c.e_omega,
            status: CommandStatus::Ok,
        })
    }

    /// Command and accelerations at `s` and `t = 0`.
    pub fn evaluate(&self, s: &State) -> Result<Evaluation, EvalError> {
        self.evaluate_at(0.0, s)
    }

    /// Command and accelerations at time `t` and state `s`.
    pub fn evaluate_at(&self, t: f64, s: &State) -> Result<Evaluation, EvalError> {
        let command = self.control_at(t, s)?;
        let accel = self.dynamics(s, &command.input())?;
        Ok(Evaluation { accel, command })
    }

    /// Accelerations at `s` under a held command (zero-order hold).
    pub fn evaluate_held(&self, s: &State, command: &Command) -> Result<Evaluation, EvalError> {
        let accel = self.dynamics(s, &command.input())?;
        Ok(Evaluation {
            accel,
            command: command.clone(),
        })
    }
}

/// The sizes of a state for messages: `|x|`, `|v|`, `|Omega|`, the largest `|omega_i|`.
fn sizes(s: &State) -> String {
    use quadcable_verify::case::Num;
    let link = s.omega.iter().map(|w| w.norm()).fold(0.0, f64::max);
    format!(
        "|x| = {} m, |v| = {} m/s, |Omega| = {} rad/s, max |omega_i| = {} rad/s",
        Num(s.x.norm()),
        Num(s.v.norm()),
        Num(s.omega_body.norm()),
        Num(link)
    )
}

/// The command of the `control_slice` / `track_slice` layout (`CONTROL_LEN` values).
fn decode_control(out: &[f64; CONTROL_LEN]) -> Command {
    let v = |k: usize| Vector3::new(out[k], out[k + 1], out[k + 2]);
    let status = if out[4] >= 1.5 {
        CommandStatus::HeadingDegenerate
    } else if out[4] >= 0.5 {
        CommandStatus::ThrustDegenerate
    } else {
        CommandStatus::Ok
    };
    Command {
        f: out[0],
        moment: v(1),
        a: v(5),
        r_c: Matrix3::from_fn(|r, c| out[14 + 3 * r + c]),
        omega_c: v(23),
        omega_c_dot: v(26),
        e_r: v(29),
        e_omega: v(32),
        status,
    }
}
