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
}

#[cfg_attr(not(feature = "faults"), allow(dead_code))]
impl Fault {
    /// Every seeded fault (not [`Fault::None`]).
    pub const ALL: [Fault; 6] = [
        Fault::FlippedSign,
        Fault::DroppedTerm,
        Fault::SwappedLinkIndex,
        Fault::WrongMass,
        Fault::TransposedJacobianBlock,
        Fault::WrongChartTerm,
    ];
}
