//! The reconfiguration policy of reconfigurable PM-SLAM (the paper's §3, Figure 1).
//!
//! Every frame, the [`Reconfigurator`] feeds the frame's computation time α and estimation
//! error β to a Mamdani fuzzy engine (from [`fuzzy_mamdani`]) and gets a confidence in the
//! feature configuration that produced the frame. When the confidence falls below the
//! threshold, it switches to the next configuration of an ordered list (the paper: SURF, then
//! saliency blobs). The decision takes effect from the next frame.
//!
//! Two options go beyond the paper and are off by default: a minimum dwell (frames to stay in
//! a configuration before another switch) and a way back (return to the previous
//! configuration once the confidence has recovered above a second threshold, the paper's
//! "future work").
//!
//! Every frame yields a [`Decision`] with its inputs, so a person can see why it switched.
//!
//! ```
//! use fuzzy_mamdani::{Engine, EngineDef};
//! use pmslam_reconf::{Action, Policy, Reconfigurator};
//!
//! let engine = Engine::new(EngineDef::paper())?;
//! let policy = Policy { threshold: 0.5, ..Policy::default() };
//! let mut r = Reconfigurator::new(engine, policy, vec!["surf".into(), "saliency".into()])?;
//! // a fast, accurate frame: confidence 5/6, stay
//! assert_eq!(r.step(0, 0.02, 0.1)?.action, Action::Stay);
//! // a slow frame: confidence 1/6 < 0.5, switch to saliency for the next frame
//! let d = r.step(1, 0.30, 0.1)?;
//! assert_eq!(d.action, Action::Switch { from: 0, to: 1 });
//! assert_eq!(r.current_name(), "saliency");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

use fuzzy_mamdani::Engine;

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReconfError {
    /// The list of configurations is empty.
    #[error("reconf.order: the list of feature configurations is empty")]
    NoConfigurations,
    /// A name appears twice in the list.
    #[error("reconf.order: `{0}` appears twice")]
    DuplicateConfiguration(String),
    /// A policy value is out of range.
    #[error("reconf.{key}: {message}")]
    Policy {
        /// The key (`threshold`, `recover_above`, ...).
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The engine is not a two-input, one-output system.
    #[error(
        "fis: the reconfigurator needs an engine with 2 inputs (time, error) and at least 1 output, found {inputs} inputs and {outputs} outputs"
    )]
    EngineShape {
        /// Inputs of the engine.
        inputs: usize,
        /// Outputs of the engine.
        outputs: usize,
    },
    /// The engine can give a non-finite confidence for some input (a `no_rule` of NaN where
    /// the rules do not cover every input, a disabled output, or terms whose values are not
    /// bounded): NaN is never below a threshold, so the switch could never trigger.
    #[error(
        "fis: the engine can give a NaN or infinite confidence for some input (an output without a rule for part of the input space and no_rule = \"nan\", a disabled output, or unbounded terms); cover the inputs or set no_rule to a value"
    )]
    CanOutputNan,
    /// The fuzzy engine refused the frame's inputs (e.g. a NaN time or error).
    #[error("frame {frame}: {source}")]
    Fuzzy {
        /// Frame index.
        frame: usize,
        /// The engine's error.
        #[source]
        source: fuzzy_mamdani::Error,
    },
}

/// Tuning of the policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Policy {
    /// Switch when the confidence is below this (in the output's range, e.g. [0, 1]).
    pub threshold: f64,
    /// Frames to stay in a configuration after a switch before another switch may happen
    /// (0: the paper's behaviour, switch as soon as the confidence is low).
    pub min_dwell_frames: usize,
    /// When set, return to the previous configuration once the confidence is at or above
    /// this value (must be above `threshold`, for hysteresis). `None`: never go back (the
    /// paper).
    pub recover_above: Option<f64>,
}

impl Default for Policy {
    fn default() -> Self {
        Policy { threshold: 0.5, min_dwell_frames: 0, recover_above: None }
    }
}

impl Policy {
    /// Checks the policy against the confidence's range `[low, high]` (the engine's first
    /// output): a finite threshold inside it, and `recover_above` above the threshold (for
    /// hysteresis) and inside it.
    ///
    /// # Errors
    /// [`ReconfError::Policy`] naming the key and the value.
    pub fn validate(&self, range: [f64; 2]) -> Result<(), ReconfError> {
        let [low, high] = range;
        if !(self.threshold.is_finite() && self.threshold >= low && self.threshold <= high) {
            return Err(ReconfError::Policy {
                key: "threshold",
                message: format!("must be in [{low}, {high}], found {}", self.threshold),
            });
        }
        if let Some(r) = self.recover_above
            && !(r.is_finite() && r > self.threshold && r <= high)
        {
            return Err(ReconfError::Policy {
                key: "recover_above",
                message: format!(
                    "must be above reconf.threshold {} (hysteresis) and at most {high}, found {r}",
                    self.threshold
                ),
            });
        }
        Ok(())
    }
}

/// What the reconfigurator decided on a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Keep the current configuration.
    Stay,
    /// Below the threshold, but a switch is not possible now (the last configuration is
    /// running, or the minimum dwell has not elapsed).
    Hold,
    /// Switch from configuration `from` to `to` (indices in the list) for the next frame.
    Switch {
        /// Index of the configuration that produced this frame.
        from: usize,
        /// Index of the configuration for the next frame.
        to: usize,
    },
}

/// One frame's decision with everything it was based on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Frame index as given to [`Reconfigurator::step`].
    pub frame: usize,
    /// Configuration (index) that produced the frame.
    pub configuration: usize,
    /// Computation time α fed to the engine.
    pub time: f64,
    /// Error β fed to the engine.
    pub error: f64,
    /// The engine's confidence.
    pub confidence: f64,
    /// Firing strengths of the engine's first two rules (NaN where there are fewer).
    pub rule_strengths: [f64; 2],
    /// What was decided.
    pub action: Action,
}

/// The policy, its engine and the ordered list of configurations.
#[derive(Debug)]
pub struct Reconfigurator {
    engine: Engine,
    state: fuzzy_mamdani::State,
    policy: Policy,
    names: Vec<String>,
    current: usize,
    /// Frames spent in the current configuration.
    dwell: usize,
    /// Configurations left behind, most recent last (for `recover_above`).
    history: Vec<usize>,
}

impl Reconfigurator {
    /// A reconfigurator starting on the first configuration of `names`. The engine's first
    /// input is the time, its second the error, its first output the confidence.
    pub fn new(engine: Engine, policy: Policy, names: Vec<String>) -> Result<Self, ReconfError> {
        if names.is_empty() {
            return Err(ReconfError::NoConfigurations);
        }
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(ReconfError::DuplicateConfiguration(n.clone()));
            }
        }
        Self::check_engine(&engine)?;
        let out = &engine.definition().outputs[0];
        let range = [out.min, out.max];
        policy.validate(range)?;
        let state = engine.state();
        Ok(Reconfigurator {
            engine,
            state,
            policy,
            names,
            current: 0,
            dwell: 0,
            history: Vec::new(),
        })
    }

    /// Whether `engine` can drive a reconfigurator: two inputs (time, error), at least one
    /// output, and a confidence that is finite for every input.
    ///
    /// # Errors
    /// [`ReconfError::EngineShape`] or [`ReconfError::CanOutputNan`].
    pub fn check_engine(engine: &Engine) -> Result<(), ReconfError> {
        if engine.num_inputs() != 2 || engine.num_outputs() < 1 {
            return Err(ReconfError::EngineShape {
                inputs: engine.num_inputs(),
                outputs: engine.num_outputs(),
            });
        }
        if engine.can_output_nan() {
            return Err(ReconfError::CanOutputNan);
        }
        Ok(())
    }

    /// Index of the configuration in use for the next frame.
    pub fn current(&self) -> usize {
        self.current
    }

    /// Name of the configuration in use for the next frame.
    pub fn current_name(&self) -> &str {
        &self.names[self.current]
    }

    /// The configurations, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The policy.
    pub fn policy(&self) -> &Policy {
        &self.policy
    }

    /// The confidence for a (time, error) pair, without deciding anything.
    pub fn confidence(&mut self, time: f64, error: f64) -> Result<f64, fuzzy_mamdani::Error> {
        Ok(self.engine.evaluate(&mut self.state, &[time, error])?[0])
    }

    /// Takes frame `frame`'s computation time and error, and decides the configuration of
    /// the next frame. On error (e.g. a NaN input) nothing changes.
    pub fn step(&mut self, frame: usize, time: f64, error: f64) -> Result<Decision, ReconfError> {
        let confidence =
            self.confidence(time, error).map_err(|source| ReconfError::Fuzzy { frame, source })?;
        let f = self.state.firing_strengths();
        let rule_strengths =
            [f.first().copied().unwrap_or(f64::NAN), f.get(1).copied().unwrap_or(f64::NAN)];
        let from = self.current;
        self.dwell += 1;
        let settled = self.dwell > self.policy.min_dwell_frames;
        let action = if confidence < self.policy.threshold {
            if from + 1 < self.names.len() && settled {
                Action::Switch { from, to: from + 1 }
            } else {
                Action::Hold
            }
        } else {
            match (self.policy.recover_above, self.history.last()) {
                (Some(r), Some(&back)) if confidence >= r && settled => {
                    Action::Switch { from, to: back }
                }
                _ => Action::Stay,
            }
        };
        if let Action::Switch { to, .. } = action {
            if to > from {
                self.history.push(from);
            } else {
                self.history.pop();
            }
            self.current = to;
            self.dwell = 0;
        }
        Ok(Decision { frame, configuration: from, time, error, confidence, rule_strengths, action })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fuzzy_mamdani::EngineDef;

    fn names() -> Vec<String> {
        vec!["surf".into(), "saliency".into()]
    }

    fn make(policy: Policy) -> Reconfigurator {
        Reconfigurator::new(Engine::new(EngineDef::paper()).unwrap(), policy, names()).unwrap()
    }

    /// Runs (time, error) frames and returns the configuration used for each frame.
    fn run(r: &mut Reconfigurator, frames: &[(f64, f64)]) -> Vec<usize> {
        frames
            .iter()
            .enumerate()
            .map(|(i, &(t, e))| r.step(i, t, e).unwrap().configuration)
            .collect()
    }

    const GOOD: (f64, f64) = (0.02, 0.1); // confidence 5/6
    const BAD: (f64, f64) = (0.30, 0.1); // confidence 1/6

    #[test]
    fn switches_once_and_stays_on_the_last_configuration() {
        let mut r = make(Policy::default());
        assert_eq!(run(&mut r, &[GOOD, BAD, BAD, GOOD, BAD]), vec![0, 0, 1, 1, 1]);
        let d = r.step(9, BAD.0, BAD.1).unwrap();
        assert_eq!(d.action, Action::Hold);
        assert!((d.confidence - 1.0 / 6.0).abs() < 1e-12);
        assert_eq!(d.rule_strengths, [0.0, 1.0]);
    }

    #[test]
    fn minimum_dwell_delays_the_switch() {
        let mut r = make(Policy { min_dwell_frames: 3, ..Policy::default() });
        assert_eq!(run(&mut r, &[BAD, BAD, BAD, BAD, BAD]), vec![0, 0, 0, 0, 1]);
    }

    #[test]
    fn recovery_goes_back_with_hysteresis() {
        let mut r = make(Policy { recover_above: Some(0.8), ..Policy::default() });
        // 0.6 confidence (between threshold and recovery) keeps saliency; 5/6 goes back.
        let mid = (0.10, 0.7); // w = max(0.25, 0.133) = 0.25 -> confidence ~0.69
        let c = r.confidence(mid.0, mid.1).unwrap();
        assert!(c > 0.5 && c < 0.8, "{c}");
        assert_eq!(run(&mut r, &[BAD, mid, mid, GOOD, GOOD]), vec![0, 1, 1, 1, 0]);
    }

    #[test]
    fn bad_inputs_and_definitions_are_refused() {
        let mut r = make(Policy::default());
        let e = r.step(4, f64::NAN, 0.1).unwrap_err();
        assert_eq!(e.to_string(), "frame 4: input `time` is NaN");
        assert_eq!(r.current(), 0);
        let engine = || Engine::new(EngineDef::paper()).unwrap();
        assert!(matches!(
            Reconfigurator::new(engine(), Policy::default(), vec![]),
            Err(ReconfError::NoConfigurations)
        ));
        assert!(matches!(
            Reconfigurator::new(engine(), Policy::default(), vec!["a".into(), "a".into()]),
            Err(ReconfError::DuplicateConfiguration(_))
        ));
        // One rule of the paper's two leaves part of the inputs with no rule firing; with
        // `no_rule = nan` that part gives a NaN confidence, which no threshold catches.
        let mut def = EngineDef::paper();
        def.rules.truncate(1);
        def.outputs[0].no_rule = fuzzy_mamdani::NoRuleFired::Nan;
        let partial = Engine::new(def.clone()).unwrap();
        assert!(partial.can_output_nan());
        let e = Reconfigurator::new(partial, Policy::default(), names()).unwrap_err();
        assert!(matches!(e, ReconfError::CanOutputNan), "{e}");
        // The same rules with a value for "no rule fired" are accepted.
        def.outputs[0].no_rule = fuzzy_mamdani::NoRuleFired::Default(0.0);
        assert!(Reconfigurator::new(Engine::new(def).unwrap(), Policy::default(), names()).is_ok());
        let bad = Policy { recover_above: Some(0.4), ..Policy::default() };
        let e = Reconfigurator::new(engine(), bad, names()).unwrap_err();
        assert!(
            e.to_string().starts_with("reconf.recover_above: must be above reconf.threshold 0.5")
        );
    }
}
