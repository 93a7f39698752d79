//! SURF and saliency features (work in progress: see issues 5 and 6).
#![deny(missing_docs)]
