//! Signal processing for gearscope: the Hilbert transform, spectra,
//! time-synchronous averaging and empirical mode decomposition.
#![deny(missing_docs)]
