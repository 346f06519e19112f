//! Seeded faults: deliberate errors the model and the linearization trace on request, so that the
//! checks can show they reject wrong code. Public only with the `faults` feature, which only the
//! checks enable; the generator's default API and everything it emits know no fault.

/// A deliberate error, traced on request so that the verification suite can show it rejects
/// wrong code (seeded-fault detection). [`Fault::None`] is the model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
// Without the feature only `Fault::None` is ever built: the other variants are dead there.
#[cfg_attr(not(feature = "faults"), allow(dead_code))]
pub enum Fault {
    /// The correct model.
    #[default]
    None,
    /// A flipped sign: the centripetal term `l_n |omega_n|^2` of the last tension equation.
    FlippedSign,
    /// A dropped term: the gyroscopic moment `Omega x J Omega` of eq. (Wdot).
    DroppedTerm,
    /// A swapped link index: the quadrotor is pulled along the last link instead of the first
    /// (no fault for `n = 1`).
    SwappedLinkIndex,
    /// A wrong mass: the last diagonal entry of the tension system (the analogue of one `M_ij`)
    /// uses `m_{n-1} + m_n` (or `m + m_1` for `n = 1`) in place of `m_n`.
    WrongMass,
    /// A transposed Jacobian block: `d Omega_dot / d dOmega` is emitted transposed.
    TransposedJacobianBlock,
    /// A wrong chart term: the attitude transport `-Omega x eta / 2` of the linearization loses
    /// its factor 1/2.
    WrongChartTerm,
    /// One term off by 1e-6 of itself: the gyroscopic moment `Omega x J Omega` of eq. (Wdot)
    /// scaled by `1 + 1e-6`.
    GyroscopicScaled,
    /// One term off by 1e-6 of itself: the centripetal term `l_1 |omega_1|^2` of the first
    /// tension equation scaled by `1 + 1e-6`.
    CentripetalScaled,
    /// A chart factor off by 1e-4: the attitude transport `-Omega x eta / 2` of the
    /// linearization uses `(1 + 1e-4) / 2`.
    ChartFactorOff,
    /// A feed-forward term that vanishes at hover: eq. (Mi) loses `J hat(Omega) R^T R_c Omega_c`
    /// (zero when the quadrotor does not rotate or the commanded attitude is still).
    FeedForwardDropped,
    /// One term of one jet recurrence at order 2 dropped in the flat map: `s_1 q_1` in the
    /// division `q_n = F_n / |F_n|` of the last link (zero at hover, where `s_1 = 0`).
    FlatJetTerm,
    /// The flat map's Newton law of link 1 uses `m_1 (1 + 1e-6)`.
    FlatLinkMass,
    /// The tracking controller's time seed `ref.q[i][1] -> ref.q[i][2]` missing from its
    /// derivatives (zero when the reference links do not accelerate).
    TrackingTimeSeedDropped,
    /// A tracking-force term with the wrong sign: the last link's direction term
    /// `k_q_n P (q_n - q_n,ref)` of eq. (A) about the reference subtracted (zero on the
    /// trajectory and at hover, so no law row sees it).
    TrackingLinkGainSign,
    /// A heading-acceleration term dropped: the flat map reads `b1d''` as zero (invisible for a
    /// constant heading and a constant yaw rate, whose `b1d''` lies along `b1d`).
    FlatHeadingAcceleration,
    /// The controllers' heading floor absolute, `|b3c x b1d| < MIN_HEADING_SINE` instead of
    /// `MIN_HEADING_SINE |b1d|` (the same for a unit heading).
    HeadingFloorAbsolute,
    /// The first row of every declared function's tangent Jacobian scaled by `1 + 1e-4`
    /// (`payload_state_jacobian`: `d x_n[0]`).
    DeclaredJacobianScaled,
}

#[cfg_attr(not(feature = "faults"), allow(dead_code))]
impl Fault {
    /// Every seeded fault (not [`Fault::None`]).
    pub const ALL: [Fault; 10] = [
        Fault::FlippedSign,
        Fault::DroppedTerm,
        Fault::SwappedLinkIndex,
        Fault::WrongMass,
        Fault::TransposedJacobianBlock,
        Fault::WrongChartTerm,
        Fault::GyroscopicScaled,
        Fault::CentripetalScaled,
        Fault::ChartFactorOff,
        Fault::FeedForwardDropped,
    ];

    /// The seeded faults of the flat map, the tracking controller and the controllers' floors,
    /// owned by the flat, tracking and floor rows.
    pub const FLAT: [Fault; 6] = [
        Fault::FlatJetTerm,
        Fault::FlatLinkMass,
        Fault::TrackingTimeSeedDropped,
        Fault::TrackingLinkGainSign,
        Fault::FlatHeadingAcceleration,
        Fault::HeadingFloorAbsolute,
    ];

    /// The seeded faults of the declared functions' Jacobians, which the checks of
    /// [`crate::check`] own.
    pub const DECLARED: [Fault; 1] = [Fault::DeclaredJacobianScaled];

    /// The row of `quadcable verify` (its `function` column) that owns this fault: the check
    /// that must reject it, whatever the other rows say.
    pub const fn owner(self) -> &'static str {
        match self {
            Fault::None => "",
            Fault::FlippedSign | Fault::CentripetalScaled => "tensions",
            Fault::DroppedTerm
            | Fault::SwappedLinkIndex
            | Fault::WrongMass
            | Fault::GyroscopicScaled => "forward_dynamics",
            Fault::TransposedJacobianBlock => "jacobians",
            Fault::WrongChartTerm | Fault::ChartFactorOff => "linearize",
            Fault::FeedForwardDropped => "control: attitude law",
            Fault::FlatJetTerm => "flat_map",
            Fault::FlatLinkMass => "flat_residual",
            Fault::TrackingTimeSeedDropped => "tracking: attitude law",
            Fault::TrackingLinkGainSign => "tracking: reference",
            Fault::FlatHeadingAcceleration => "flat_map",
            Fault::HeadingFloorAbsolute => "control: floors",
            Fault::DeclaredJacobianScaled => "payload_state_jacobian: jacobian",
        }
    }

    /// A short name (`flipped_sign`, ...), as the detection table prints it.
    pub const fn name(self) -> &'static str {
        match self {
            Fault::None => "none",
            Fault::FlippedSign => "flipped_sign",
            Fault::DroppedTerm => "dropped_term",
            Fault::SwappedLinkIndex => "swapped_link_index",
            Fault::WrongMass => "wrong_mass",
            Fault::TransposedJacobianBlock => "transposed_jacobian_block",
            Fault::WrongChartTerm => "wrong_chart_term",
            Fault::GyroscopicScaled => "gyroscopic_1e-6",
            Fault::CentripetalScaled => "centripetal_1e-6",
            Fault::ChartFactorOff => "chart_factor_1e-4",
            Fault::FeedForwardDropped => "feed_forward_vanishing_at_hover",
            Fault::FlatJetTerm => "flat_jet_term",
            Fault::FlatLinkMass => "flat_link_mass_1e-6",
            Fault::TrackingTimeSeedDropped => "tracking_time_seed_dropped",
            Fault::TrackingLinkGainSign => "tracking_link_gain_sign",
            Fault::FlatHeadingAcceleration => "flat_heading_acceleration",
            Fault::HeadingFloorAbsolute => "heading_floor_absolute",
            Fault::DeclaredJacobianScaled => "declared_jacobian_1e-4",
        }
    }
}
