//! The feature stages of the ladder's rungs: SURF (detector, descriptor, descriptor tracker)
//! and saliency (Itti–Koch–Niebur blobs, the k-NN tracker), each tuned by its rung.

use crate::config::{FeatureKind, Rung};
use crate::error::Error;
use crate::features::FeatureStage;
use crate::features::stage::{SaliencyStage, SurfStage};

/// One stage per rung, in order.
///
/// # Errors
/// [`Error::Stages`] when a stage refuses its parameters.
pub fn build_stages(rungs: &[Rung]) -> crate::Result<Vec<Box<dyn FeatureStage>>> {
    let invalid = |e: crate::features::FeatureError| Error::Stages(e.to_string());
    rungs
        .iter()
        .map(|rung| -> crate::Result<Box<dyn FeatureStage>> {
            let f = &rung.features;
            Ok(match rung.kind {
                FeatureKind::Surf => Box::new(
                    SurfStage::new(f.surf.clone(), f.surf_tracker.clone(), f.kernels)
                        .map_err(invalid)?,
                ),
                FeatureKind::Saliency => Box::new(
                    SaliencyStage::new(f.saliency.clone(), f.saliency_tracker.clone())
                        .map_err(invalid)?,
                ),
            })
        })
        .collect()
}
