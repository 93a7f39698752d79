//! Reconfiguration policy (work in progress: see issue 7).
#![deny(missing_docs)]
