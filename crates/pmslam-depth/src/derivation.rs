//! The geometry of Direct Depth, and why Eq. (3) is implemented as it is (documentation only).
//!
//! Draft; completed below.
