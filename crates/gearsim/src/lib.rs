//! Simulator of a single-stage spur-gear pair with backlash, time-varying mesh
//! stiffness, static transmission error, a cracked tooth and wind-turbulence
//! load (paper section 4 and appendix A).
#![deny(missing_docs)]
