//! EKF-SLAM for a planar rover (work in progress: see issue 3).
#![deny(missing_docs)]
