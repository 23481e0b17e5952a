//! Dynamic mode decomposition (DMD), its multi-resolution variant (mrDMD) and
//! time-delay (Hankel) embeddings of scalar signals.
//!
//! Paper sections 3.1-3.3 (Algorithms 1 and 2); semantics follow PyDMD's
//! `DMD` and `MrDMD` as fixed in DESIGN.md section 2.
#![deny(missing_docs)]
