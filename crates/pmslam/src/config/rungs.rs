//! The ladder's rungs: named feature configurations (`[rung.NAME]`).
//!
//! `[reconf] order` names the rungs from the richest to the cheapest. Two names are built in:
//! `surf` is `[surf]` (with `[surf.tracker]`) and `saliency` is `[saliency]`. Any other name
//! is a `[rung.NAME]` table: a `kind`, and the keys of that kind's section that differ from
//! it, so a bounded SURF is written as
//!
//! ```toml
//! [rung.surf_150]
//! kind = "surf"
//! surf = { max_points = 150 }   # [surf] with its 150 strongest points a frame
//! ```
//!
//! A rung's keys are applied over the run's `[surf]` (or `[saliency]`) after every layer, and
//! validated by pmslam-features like the section itself; errors name `rung.NAME.surf.KEY`.

use std::collections::BTreeMap;

use serde::Deserialize;

use super::FeaturesConfig;
use super::features::{SaliencySection, SurfSection};
use super::values::KeyError;
use crate::features::FeatureKind;

/// One rung: a named feature configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Rung {
    /// The name `[reconf] order` and the logs use.
    pub name: String,
    /// Which stage runs.
    pub kind: FeatureKind,
    /// Its tuning (only `kind`'s part matters).
    pub features: FeaturesConfig,
}

impl Rung {
    /// The built-in rung of `kind`: its section of `features` as it is.
    pub fn builtin(kind: FeatureKind, features: &FeaturesConfig) -> Rung {
        Rung { name: kind.name().to_string(), kind, features: features.clone() }
    }
}

/// `[rung.NAME]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RungSection {
    kind: Option<FeatureKind>,
    surf: Option<SurfSection>,
    saliency: Option<SaliencySection>,
}

/// Whether `name` may name a rung: lower-case ASCII letters, digits and `_`, starting with a
/// letter, and not a built-in name.
fn check_name(name: &str) -> Result<(), KeyError> {
    let path = format!("rung.{name}");
    if [FeatureKind::Surf, FeatureKind::Saliency].iter().any(|k| k.name() == name) {
        return Err(KeyError::new(path, "is a built-in configuration: tune it in its own section"));
    }
    let ok = name.starts_with(|c: char| c.is_ascii_lowercase())
        && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(KeyError::new(path, "a rung's name is lower-case letters, digits and `_`"))
    }
}

/// The rungs every configuration has unless it retunes them: a bounded SURF, `[surf]` with
/// its strongest points only (`configs/default.toml` says why this bound).
pub(crate) const DEFAULT_RUNGS: &str =
    "[rung.surf_bounded]\nkind = \"surf\"\nsurf = { max_points = 300 }\n";

/// [`DEFAULT_RUNGS`] as a table, to merge under the configuration files.
pub(crate) fn default_table() -> toml::Table {
    DEFAULT_RUNGS.parse().unwrap_or_default()
}

/// [`DEFAULT_RUNGS`] resolved over `features`.
pub(crate) fn defaults(features: &FeaturesConfig) -> Vec<Rung> {
    #[derive(Deserialize)]
    struct Only {
        rung: BTreeMap<String, RungSection>,
    }
    toml::from_str::<Only>(DEFAULT_RUNGS)
        .ok()
        .and_then(|o| resolve(&o.rung, features).ok())
        .unwrap_or_default()
}

/// `sections` applied over `features` (the run's, every layer applied), in name order.
pub(crate) fn resolve(
    sections: &BTreeMap<String, RungSection>,
    features: &FeaturesConfig,
) -> Result<Vec<Rung>, KeyError> {
    sections
        .iter()
        .map(|(name, section)| {
            check_name(name)?;
            let within = |e: KeyError| KeyError::new(format!("rung.{name}.{}", e.path), e.message);
            let mut tuned = features.clone();
            let kind = section.kind.ok_or_else(|| {
                KeyError::new(format!("rung.{name}.kind"), "missing: \"surf\" or \"saliency\"")
            })?;
            match (kind, &section.surf, &section.saliency) {
                (FeatureKind::Surf, surf, None) => {
                    let over = surf.clone().unwrap_or_default();
                    (tuned.surf, tuned.surf_tracker) =
                        over.apply(&features.surf, &features.surf_tracker).map_err(within)?;
                }
                (FeatureKind::Saliency, None, blobs) => {
                    let over = blobs.clone().unwrap_or_default();
                    let base = (&features.saliency, &features.saliency_tracker);
                    (tuned.saliency, tuned.saliency_tracker) =
                        over.apply(base.0, base.1).map_err(within)?;
                }
                (kind, _, _) => {
                    let other = if kind == FeatureKind::Surf { "saliency" } else { "surf" };
                    return Err(KeyError::new(
                        format!("rung.{name}.{other}"),
                        format!("a `{kind}` rung is tuned by rung.{name}.{kind} only"),
                    ));
                }
            }
            Ok(Rung { name: name.clone(), kind, features: tuned })
        })
        .collect()
}

/// The ladder `order` names: built-in rungs from `features`, the others from `rungs`. Every
/// rung runs `features.kernels` (the CPU kernels are the program's choice, not a rung's).
///
/// # Errors
/// The position of the first name that is neither built in nor defined, with the names
/// that are.
pub(crate) fn ladder(
    order: &[String],
    rungs: &[Rung],
    features: &FeaturesConfig,
) -> Result<Vec<Rung>, KeyError> {
    order
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let builtin = [FeatureKind::Surf, FeatureKind::Saliency]
                .into_iter()
                .find(|k| k.name() == name)
                .map(|k| Rung::builtin(k, features));
            let named = || {
                rungs.iter().find(|r| &r.name == name).map(|r| {
                    let mut rung = r.clone();
                    rung.features.kernels = features.kernels;
                    rung
                })
            };
            builtin.or_else(named).ok_or_else(|| {
                let mut known = vec!["`surf`".to_string(), "`saliency`".to_string()];
                known.extend(rungs.iter().map(|r| format!("`{}`", r.name)));
                KeyError::new(
                    format!("reconf.order[{i}]"),
                    format!(
                        "unknown configuration `{name}`: expected {} (a [rung.NAME] table defines another)",
                        known.join(", ")
                    ),
                )
            })
        })
        .collect()
}
