//! The feature configurations by name: `surf` (SURF + descriptor tracker, default
//! parameters) and `saliency` (Itti–Koch–Niebur blobs with the crate's `planetary` tuning,
//! measured on simulated regolith, + the k-NN tracker).

use crate::features::FeatureStage;
use crate::features::knn::KnnParams;
use crate::features::saliency::{SaliencyParams, SaliencyStage};
use crate::features::surf::{SurfParams, SurfStage};
use crate::features::track::TrackerParams;
use crate::pipeline::PipelineError;

/// Builds one stage per name, in order (`surf`, `saliency`).
pub fn build(names: &[String]) -> Result<Vec<Box<dyn FeatureStage>>, PipelineError> {
    let invalid = |e: crate::features::FeatureError| PipelineError::Stages(e.to_string());
    names
        .iter()
        .map(|name| -> Result<Box<dyn FeatureStage>, PipelineError> {
            match name.as_str() {
                "surf" => Ok(Box::new(
                    SurfStage::new(SurfParams::default(), TrackerParams::default())
                        .map_err(invalid)?,
                )),
                "saliency" => Ok(Box::new(
                    SaliencyStage::new(SaliencyParams::planetary(), KnnParams::default())
                        .map_err(invalid)?,
                )),
                other => Err(PipelineError::Stages(format!(
                    "unknown feature configuration `{other}` (known: {})",
                    crate::config::FEATURE_CONFIGURATIONS.join(", ")
                ))),
            }
        })
        .collect()
}
