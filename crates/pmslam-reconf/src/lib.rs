//! The reconfiguration policy of reconfigurable PM-SLAM (the paper's §3, Figure 1).
//!
//! Every frame, the [`Reconfigurator`] feeds the frame's computation time α and estimation
//! error β to a Mamdani fuzzy engine (from [`fuzzy_mamdani`]) and gets a confidence in the
//! feature configuration that produced the frame. The configurations form a ladder, from the
//! richest (index 0) to the cheapest. When the confidence falls below the threshold, the
//! reconfigurator steps down a rung, to the next, cheaper configuration (the paper: SURF, then
//! saliency blobs). The decision takes effect from the next frame.
//!
//! Options beyond the paper, all off in [`Policy::default`] (the paper's one-way policy):
//! - [`Direction::ByCause`]: a low confidence is blamed on the input that caused it, found by
//!   asking the engine what the confidence would have been with each input at the bottom of
//!   its range. Too slow (α) steps down to a cheaper rung; too inaccurate (β) steps *up* to a
//!   richer one, since a cheaper stage would only make the map weaker ([`Cause`]).
//! - a minimum dwell: frames to stay on a rung before the next step;
//! - a way back with hysteresis: step up a rung once the confidence is at or above a second,
//!   higher threshold (`recover_above`): the conditions that forced the step down have passed.
//!
//! Every frame yields a [`Decision`] with its inputs and, for a step, its cause, so a person
//! can see why it moved.
//!
//! ```
//! use fuzzy_mamdani::{Engine, EngineDef};
//! use pmslam_reconf::{Action, Cause, Policy, Reconfigurator};
//!
//! let engine = Engine::new(EngineDef::paper())?;
//! let policy = Policy { threshold: 0.5, ..Policy::default() };
//! let mut r = Reconfigurator::new(engine, policy, vec!["surf".into(), "saliency".into()])?;
//! // a fast, accurate frame: confidence 5/6, stay
//! assert_eq!(r.step(0, 0.02, 0.1)?.action, Action::Stay);
//! // a slow frame: confidence 1/6 < 0.5, switch to saliency for the next frame
//! let d = r.step(1, 0.30, 0.1)?;
//! assert_eq!(d.action, Action::Switch { from: 0, to: 1, cause: Cause::Slow });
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

/// Which way a low confidence moves along the ladder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Direction {
    /// Always down, to the next, cheaper configuration (the paper).
    #[default]
    Down,
    /// Down when the frame was too slow, up to the richer configuration when it was too
    /// inaccurate ([`Cause`]).
    ByCause,
}

/// Why the confidence was low, or why a step was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cause {
    /// The time alone: with the error where it was and the time at the bottom of its range,
    /// the confidence would have reached the threshold; with the time where it was and the
    /// error at the bottom, it would not.
    Slow,
    /// The error alone (the same test, the inputs' roles swapped).
    Inaccurate,
    /// Either input alone, or neither alone, would have kept the confidence low.
    Both,
    /// The confidence recovered to `recover_above`: the way back.
    Recovered,
}

impl Cause {
    /// The name used in the run's logs.
    pub fn name(self) -> &'static str {
        match self {
            Cause::Slow => "slow",
            Cause::Inaccurate => "inaccurate",
            Cause::Both => "slow_and_inaccurate",
            Cause::Recovered => "recovered",
        }
    }
}

/// Tuning of the policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Policy {
    /// Step when the confidence is below this (in the output's range, e.g. [0, 1]).
    pub threshold: f64,
    /// Frames to stay on a rung after a step before another step may happen (0: the paper's
    /// behaviour, step as soon as the confidence is low).
    pub min_dwell_frames: usize,
    /// When set, step up a rung once the confidence is at or above this value (must be above
    /// `threshold`, for hysteresis). `None`: never go back (the paper).
    pub recover_above: Option<f64>,
    /// Which way a low confidence steps (the paper: always down).
    pub direction: Direction,
}

impl Default for Policy {
    fn default() -> Self {
        Policy {
            threshold: 0.5,
            min_dwell_frames: 0,
            recover_above: None,
            direction: Direction::Down,
        }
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
    /// Below the threshold, but a step is not possible now (no rung in the direction the
    /// cause calls for, or the minimum dwell has not elapsed).
    Hold,
    /// Step from configuration `from` to `to` (indices in the ladder, 0 the richest) for the
    /// next frame.
    Switch {
        /// Index of the configuration that produced this frame.
        from: usize,
        /// Index of the configuration for the next frame.
        to: usize,
        /// Why.
        cause: Cause,
    },
}

impl Action {
    /// The name used in the run's logs: `stay`, `hold`, `step_down` or `step_up`.
    pub fn name(self) -> &'static str {
        match self {
            Action::Stay => "stay",
            Action::Hold => "hold",
            Action::Switch { from, to, .. } if to > from => "step_down",
            Action::Switch { .. } => "step_up",
        }
    }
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
    /// Below the threshold, the input blamed for it ([`Cause`]); `None` at or above it.
    pub cause: Option<Cause>,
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
        Ok(Reconfigurator { engine, state, policy, names, current: 0, dwell: 0 })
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

    /// Which input brought `confidence` (the engine's answer for `time`, `error`) below the
    /// threshold: the engine is asked again with each input at the bottom of its range.
    fn cause(&mut self, time: f64, error: f64) -> Result<Cause, fuzzy_mamdani::Error> {
        let inputs = &self.engine.definition().inputs;
        let (time_floor, error_floor) = (inputs[0].min, inputs[1].min);
        let threshold = self.policy.threshold;
        let fast_enough = self.confidence(time_floor, error)? >= threshold;
        let accurate_enough = self.confidence(time, error_floor)? >= threshold;
        Ok(match (fast_enough, accurate_enough) {
            (true, false) => Cause::Slow,
            (false, true) => Cause::Inaccurate,
            _ => Cause::Both,
        })
    }

    /// Takes frame `frame`'s computation time and error, and decides the configuration of
    /// the next frame. On error (e.g. a NaN input) nothing changes.
    pub fn step(&mut self, frame: usize, time: f64, error: f64) -> Result<Decision, ReconfError> {
        let fuzzy = |source| ReconfError::Fuzzy { frame, source };
        let confidence = self.confidence(time, error).map_err(fuzzy)?;
        let f = self.state.firing_strengths();
        let rule_strengths =
            [f.first().copied().unwrap_or(f64::NAN), f.get(1).copied().unwrap_or(f64::NAN)];
        let low = confidence < self.policy.threshold;
        let cause = if low { Some(self.cause(time, error).map_err(fuzzy)?) } else { None };
        let from = self.current;
        let settled = self.dwell + 1 > self.policy.min_dwell_frames;
        let down = (from + 1 < self.names.len()).then_some(from + 1);
        let up = from.checked_sub(1);
        let target = match (cause, self.policy.direction) {
            (Some(Cause::Inaccurate), Direction::ByCause) => up,
            (Some(_), _) => down,
            (None, _) => match self.policy.recover_above {
                Some(r) if confidence >= r => up,
                _ => None,
            },
        };
        let action = match (target, settled) {
            (Some(to), true) => {
                Action::Switch { from, to, cause: cause.unwrap_or(Cause::Recovered) }
            }
            _ if low => Action::Hold,
            _ => Action::Stay,
        };
        self.dwell += 1;
        if let Action::Switch { to, .. } = action {
            self.current = to;
            self.dwell = 0;
        }
        Ok(Decision {
            frame,
            configuration: from,
            time,
            error,
            confidence,
            rule_strengths,
            action,
            cause,
        })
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

    fn ladder(policy: Policy) -> Reconfigurator {
        let names = vec!["surf".into(), "surf_150".into(), "saliency".into()];
        Reconfigurator::new(Engine::new(EngineDef::paper()).unwrap(), policy, names).unwrap()
    }

    // The paper's engine: confidence = 5/6 - (2/3) w, w = max(high_time, high_error), where
    // high_time ramps over [0.05, 0.25] s and high_error over [0.5, 2.0] m.
    const SLOW: (f64, f64) = (0.30, 0.1); // w from the time alone
    const INACCURATE: (f64, f64) = (0.02, 2.4); // w from the error alone
    const BOTH: (f64, f64) = (0.30, 2.4); // either input alone keeps it low

    #[test]
    fn the_cause_is_the_input_without_which_the_confidence_would_have_been_high_enough() {
        let mut r = ladder(Policy::default());
        for ((t, e), cause) in [
            (SLOW, Some(Cause::Slow)),
            (INACCURATE, Some(Cause::Inaccurate)),
            (BOTH, Some(Cause::Both)),
            (GOOD, None),
        ] {
            assert_eq!(r.step(0, t, e).unwrap().cause, cause, "({t}, {e})");
        }
    }

    #[test]
    fn the_paper_policy_steps_down_whatever_the_cause_and_never_back() {
        let mut r = ladder(Policy::default());
        let d = r.step(0, INACCURATE.0, INACCURATE.1).unwrap();
        assert_eq!(d.action, Action::Switch { from: 0, to: 1, cause: Cause::Inaccurate });
        assert_eq!(d.action.name(), "step_down");
        assert_eq!(run(&mut r, &[GOOD, SLOW, GOOD, GOOD, SLOW]), vec![1, 1, 2, 2, 2]);
        assert_eq!(r.step(9, SLOW.0, SLOW.1).unwrap().action, Action::Hold);
    }

    #[test]
    fn by_cause_steps_down_when_slow_and_up_when_inaccurate() {
        let mut r = ladder(Policy { direction: Direction::ByCause, ..Policy::default() });
        // At the top, an inaccurate frame has nowhere richer to go.
        assert_eq!(r.step(0, INACCURATE.0, INACCURATE.1).unwrap().action, Action::Hold);
        assert_eq!(run(&mut r, &[SLOW, SLOW, GOOD]), vec![0, 1, 2]);
        let d = r.step(5, INACCURATE.0, INACCURATE.1).unwrap();
        assert_eq!(d.action, Action::Switch { from: 2, to: 1, cause: Cause::Inaccurate });
        assert_eq!(d.action.name(), "step_up");
        // Both inputs at fault: the cheaper rung, as the paper would.
        let d = r.step(6, BOTH.0, BOTH.1).unwrap();
        assert_eq!(d.action, Action::Switch { from: 1, to: 2, cause: Cause::Both });
    }

    #[test]
    fn dwell_stops_a_slow_rich_rung_and_an_inaccurate_cheap_one_from_alternating() {
        // Without dwell, SLOW on the rich rung and INACCURATE on the cheap one alternate
        // every frame; three frames of dwell make each stay three frames before moving.
        let alternate = |r: &mut Reconfigurator| -> Vec<usize> {
            (0..12)
                .map(|i| {
                    let (t, e) = if r.current() == 0 { SLOW } else { INACCURATE };
                    r.step(i, t, e).unwrap().configuration
                })
                .collect()
        };
        let two = || vec!["surf".into(), "saliency".into()];
        let make = |dwell| {
            let policy = Policy {
                direction: Direction::ByCause,
                min_dwell_frames: dwell,
                ..Policy::default()
            };
            Reconfigurator::new(Engine::new(EngineDef::paper()).unwrap(), policy, two()).unwrap()
        };
        assert_eq!(alternate(&mut make(0)), vec![0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1]);
        assert_eq!(alternate(&mut make(2)), vec![0, 0, 0, 1, 1, 1, 0, 0, 0, 1, 1, 1]);
    }

    #[test]
    fn recovery_steps_up_one_rung_at_a_time() {
        let mut r = ladder(Policy { recover_above: Some(0.8), ..Policy::default() });
        assert_eq!(run(&mut r, &[SLOW, SLOW, GOOD, GOOD, GOOD]), vec![0, 1, 2, 1, 0]);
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
