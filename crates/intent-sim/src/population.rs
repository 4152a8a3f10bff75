//! A population of synthetic subjects: parameters drawn, seeded, from
//! documented ranges around the four subjects of the experiment
//! ([`Subject::paper_subjects`]), so that recognition and assistance can be
//! evaluated on people nobody tuned anything on.
//!
//! # What is drawn, and from where
//! Every drawn parameter is independent of the others and uniform over its
//! range, or log-uniform where people differ by a factor rather than by an
//! amount ([`Spread`]). Two rules set the ranges:
//! - **Where the four subjects differ** (Fitts slope, endpoint noise,
//!   wander), the range is twice the four subjects' span, centred on it:
//!   four subjects show part of how people differ, and a population of new
//!   people should hold subjects beyond each of them on either side. As
//!   uniform draws these ranges have coefficients of variation of 10 %
//!   (slope), 23 % (endpoint noise) and 15 % (wander).
//! - **Where the four subjects agree**, the range is ±17–25 % around their
//!   common value (coefficients of variation of 10–14 %, within those of
//!   the doubled spans), unless a physiological measurement gives the range
//!   (tremor, delays).
//!
//! | parameter | range | spread | four subjects |
//! |---|---|---|---|
//! | `fitts_a` | 0.24–0.36 s | uniform | 0.30 s |
//! | `fitts_b` | 0.57–0.81 s/bit | uniform | 0.63–0.75 s/bit |
//! | `endpoint_noise` | 0.03–0.07 s | uniform | 0.04–0.06 s |
//! | `lateral_ratio` | 0.4–0.6 | uniform | 0.5 |
//! | `drift_noise` | 0.11–0.19 √s | uniform | 0.13–0.17 √s |
//! | `tremor_amplitude` | 0.075–0.30 mm | log-uniform | 0.15–0.20 mm |
//! | `tremor_frequency` | 8–12 Hz | uniform | 8.5–11.5 Hz |
//! | `governor_gain` | 3–5 | uniform | 4 |
//! | `governor_time` | 2.5–3.5 s | uniform | 3 s |
//! | `feedback_delay` | 0.10–0.14 s | uniform | 0.12 s |
//! | `reaction_time` | 0.20–0.30 s | uniform | 0.25 s |
//! | `hand_mass` | 0.4–0.6 kg | uniform | 0.5 kg |
//! | `hand_stiffness` | 120–187.5 N/m | log-uniform | 150 N/m |
//! | `hand_damping` | from the damping ratio 1/√3 | — | 10 N·s/m |
//!
//! Why each range:
//! - **Speed** (Fitts 1954; MacKenzie 1992, "Fitts' law as a research and
//!   design tool in human-computer interaction", Human–Computer Interaction
//!   7). Pointing studies with a mouse or stylus find slopes of about
//!   0.1–0.3 s/bit; our subjects' 0.63–0.75 s/bit are *effective* slopes of
//!   this task, whose Fitts width is the operator's path tolerance and whose
//!   movement time includes the governor's pacing, so the absolute values
//!   do not carry over and only the relative spread does. The slope's range
//!   (uniform, SD 0.069 s/bit, coefficient of variation 10 %) is the
//!   four subjects' span doubled. The intercept's ±20 % keeps it near
//!   measured intercepts: a real person's mouse aiming trials (GoFitts, one
//!   participant, 81 trials over 9 amplitude × width conditions: the trace
//!   file `FittsTask-P50-C00-S00-G00-2D-MB-B02.sd3` of ChrisVeigl/PlotFittsTrace,
//!   MIT licence, in the shared human data) fit a = 0.38 s and b =
//!   0.45 s/bit over the conditions' mean movement times (the trace's last
//!   time stamp; each sequence's first trial left out; `tests/population.rs`
//!   refits them). That person's slope, well above the typical mouse slope,
//!   is one more reason to carry over relative spreads only. One person
//!   cannot show a spread between people, so the data are used for nothing
//!   else.
//! - **Motor noise** (Harris & Wolpert 1998; Meyer et al. 1988). Endpoint
//!   noise is the four subjects' span doubled. The across/along ratio of
//!   endpoint errors is about one half, with errors elongated along the
//!   movement (Gordon, Ghilardi & Ghez 1994, Exp. Brain Res. 99); ±20 %
//!   around it.
//! - **Wander**: the four subjects' span doubled (its leak and floor are
//!   held at [`Subject::base`]).
//! - **Tremor.** Physiological tremor peaks between 8 and 12 Hz (Elble &
//!   Koller 1990; McAuley & Marsden 2000; about 9–10 Hz in adults: Marsden,
//!   Meadows, Lange & Watson 1969, Electroencephalogr. Clin. Neurophysiol.
//!   27), so the frequency is uniform over that band. Its amplitude differs
//!   between healthy people by more than a factor of 20 (0.0015–0.035 g
//!   peak over 97 people aged 15–80: Wade, Gresty & Findley 1982, "A
//!   normative study of postural tremor of the hand", Arch. Neurol. 39),
//!   most of them near the mode; the range spans a factor of 2 either side
//!   of the median 0.15 mm, log-uniform.
//! - **Governor** (Accot & Zhai 1997; Zhai, Kong & Ren 2004, "Speed–accuracy
//!   tradeoff in Fitts' law tasks — on the equivalency of actual and nominal
//!   pointing precision", Int. J. Human-Computer Studies 61: people given the
//!   same instruction settle on different speed–accuracy operating points).
//!   Gain ±25 %; averaging time ±17 %, which keeps it about one path segment
//!   (the reason for 3 s in [`Subject::base`]).
//! - **Delays.** Visually guided corrections start about 100–150 ms after a
//!   change of the seen hand or target (Brenner & Smeets 1997, "Fast
//!   responses of the human hand to changes in target position", J. Motor
//!   Behav. 29; Saunders & Knill 2003): 0.10–0.14 s. Simple visual reaction
//!   times of healthy adults lie between about 150 and 300 ms (Luce 1986,
//!   "Response Times", Oxford University Press): 0.20–0.30 s around the
//!   four subjects' 0.25 s.
//! - **Hand impedance.** Endpoint stiffness differs between people and
//!   grips (Mussa-Ivaldi, Hogan & Bizzi 1985; Tsuji, Morasso, Goto & Ito
//!   1995), a precision grip lying below the few hundred N/m of a braced arm
//!   (the reason for 150 N/m in [`Subject::base`]): ×/÷ 1.25, log-uniform;
//!   the effective mass of hand and fingers ±20 %. The damping is not drawn:
//!   it keeps the base hand's damping ratio, B = 2ζ√(K·m) with ζ = 1/√3
//!   (10 N·s/m at 150 N/m and 0.5 kg), so every drawn hand settles like the
//!   base one. That is our assumption, not a measurement.
//!
//! # Check against the paper's four people
//! Unassisted on the paper's scene (20 subjects of seed 3, 8 trials each,
//! trial seeds 100–107), the drawn subjects' mean execution times differ
//! with a coefficient of variation of 8 % (10 % for seed 11) and their mean
//! path errors with 17 % (18 %), trial noise included; the paper's four
//! people (its Table 1: 20.2–22.1 s, 8.9–11.8 mm) differ by 4 % and 12 %.
//! The population is somewhat wider than four people, as intended. These
//! figures were measured after the ranges were set and changed none of them.
//!
//! # What is not drawn
//! The rest of the parameters are those of [`Subject::base`]:
//! `start_delay` (the task's 1 s rest before the start, a constraint of the
//! experiment: [`crate::operator::MIN_START_DELAY`]); the plan's geometry
//! (`path_tolerance`, `target_margin`, `obstacle_margin`,
//! `align_distance`), which is the operator's reading of the task and what
//! the classes' ground truth and the random scenes' completability
//! ([`crate::random_scene`]) are defined by; `overlap`; the wander's
//! `drift_floor` and `drift_time`; `slack_time`.
//!
//! # Determinism
//! Subject `i` of seed `s` is drawn from ChaCha8 seeded with `s` on stream
//! `i`: the same on every platform, and independent of how many subjects
//! are drawn (the first 10 of 20 are the 10 of a draw of 10).
//!
//! The ranges come from the evidence above and the four subjects alone. They
//! must not be chosen by how recognition or assistance does on drawn
//! subjects: those are evaluation data.

use intent_core::math;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::operator::{Subject, SubjectError};

/// How a parameter is spread over its range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Spread {
    /// Uniform between the bounds: people differ by an amount.
    Uniform,
    /// Uniform in the logarithm: people differ by a factor.
    LogUniform,
}

/// The range one parameter is drawn from, in the parameter's own unit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamRange {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound (≥ `lo`).
    pub hi: f64,
    /// How the draws spread between the bounds.
    pub spread: Spread,
}

impl ParamRange {
    /// Uniform between `lo` and `hi`.
    pub const fn uniform(lo: f64, hi: f64) -> Self {
        ParamRange {
            lo,
            hi,
            spread: Spread::Uniform,
        }
    }

    /// Log-uniform between `lo` and `hi` (both > 0).
    pub const fn log_uniform(lo: f64, hi: f64) -> Self {
        ParamRange {
            lo,
            hi,
            spread: Spread::LogUniform,
        }
    }

    /// The value at quantile `u` in [0, 1] of the draw.
    pub fn quantile(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self.spread {
            Spread::Uniform => self.lo + (self.hi - self.lo) * u,
            // libm (intent_core::math): the same bits on every platform.
            Spread::LogUniform => self.lo * math::exp(u * math::ln(self.hi / self.lo)),
        }
    }

    /// The median of the draw: the midpoint, or the geometric mean for
    /// [`Spread::LogUniform`].
    pub fn median(&self) -> f64 {
        self.quantile(0.5)
    }

    fn check(&self, field: &'static str) -> Result<(), PopulationError> {
        let invalid = |message: String| PopulationError::Range { field, message };
        if !(self.lo.is_finite() && self.hi.is_finite() && self.lo <= self.hi) {
            return Err(invalid(format!(
                "must have finite bounds with lo <= hi (got [{}, {}])",
                self.lo, self.hi
            )));
        }
        if self.spread == Spread::LogUniform && self.lo <= 0.0 {
            return Err(invalid(format!(
                "is log-uniform and needs lo > 0 (got {})",
                self.lo
            )));
        }
        Ok(())
    }
}

/// Why a population cannot be drawn from.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PopulationError {
    /// A range is malformed.
    #[error("population: {field} {message}")]
    Range {
        /// The offending range, e.g. `fitts_b`.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// A population's JSON text does not parse
    /// ([`Population::from_json_str`]).
    #[error("population: not a population file: {0}")]
    Json(String),
    /// No population has this name ([`Population::named`]).
    #[error("population: no population is named {0:?} (default, people)")]
    Name(String),
    /// The ranges allow a subject that [`Subject::validate`] rejects.
    #[error("population: ranges allow an invalid subject: {0}")]
    Subject(#[from] SubjectError),
}

/// The ranges the subjects of a population are drawn from (module docs:
/// the defaults and their sources). Units as in [`Subject`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Population {
    /// Fitts intercept a, s.
    pub fitts_a: ParamRange,
    /// Fitts slope b, s/bit.
    pub fitts_b: ParamRange,
    /// Endpoint noise coefficient, s.
    pub endpoint_noise: ParamRange,
    /// Across/along ratio of the endpoint noise.
    pub lateral_ratio: ParamRange,
    /// Wander coefficient, √s.
    pub drift_noise: ParamRange,
    /// Tremor RMS per axis, m.
    pub tremor_amplitude: ParamRange,
    /// Tremor centre frequency, Hz.
    pub tremor_frequency: ParamRange,
    /// Governor gain.
    pub governor_gain: ParamRange,
    /// Governor averaging time, s.
    pub governor_time: ParamRange,
    /// Visual feedback latency, s.
    pub feedback_delay: ParamRange,
    /// Reaction time from a perceived acquisition to the next segment, s.
    pub reaction_time: ParamRange,
    /// Effective hand mass, kg.
    pub hand_mass: ParamRange,
    /// Hand endpoint stiffness, N/m.
    pub hand_stiffness: ParamRange,
    /// Damping ratio ζ of the hand (dimensionless): each subject's damping
    /// is 2ζ√(stiffness·mass), N·s/m.
    pub hand_damping_ratio: f64,
    /// Share of a sub-movement after which the next one starts
    /// ([`Subject::overlap`]); `None`: [`Subject::base`]'s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overlap: Option<ParamRange>,
    /// Share of a goal's radius the operator wants to be within
    /// ([`Subject::target_margin`]); `None`: [`Subject::base`]'s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_margin: Option<ParamRange>,
    /// Rest before the first movement, s ([`Subject::start_delay`], at
    /// least [`crate::operator::MIN_START_DELAY`]); `None`:
    /// [`Subject::base`]'s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_delay: Option<ParamRange>,
    /// Where the ranges come from: a fitted population's method, data and
    /// device speed scales ([`Provenance`]); `None` for the documented
    /// default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
}

/// How a fitted population was made, kept in its file beside the ranges.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The people and statistics fitted, and the method.
    pub method: String,
    /// The devices whose speed scale is known: a reach's shape is fitted in
    /// dimensionless form, its speed is the device's.
    pub devices: Vec<DeviceScale>,
}

/// The speed scale of one input device.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeviceScale {
    /// `stylus` (the simulated haptic device) or `mouse`.
    pub name: String,
    /// Median peak speed of a reach in the fitted geometry, m/s.
    pub peak_speed_mps: f64,
    /// Median movement time (onset to offset) in the fitted geometry, s.
    pub movement_time_s: f64,
    /// Where the figures come from.
    pub source: String,
}

/// The population fitted to the mousetrap tuning people (subjects 1–30)
/// by `python -m intent_assist.operator_fit`: the file
/// `populations/people.json` of this crate, frozen (its SHA-256 is in the
/// README; docs/operator-vs-human.md gives the method and what it could
/// not fit).
pub const PEOPLE_POPULATION: &str = include_str!("../populations/people.json");

/// Parameters a subject of a [`Population`] draws, in draw order: the
/// 13 of every population, then the optional ones.
pub const DRAWN: usize = 16;

/// Damping ratio of [`Subject::base`]'s hand: 10 N·s/m / (2√(150 N/m ·
/// 0.5 kg)) = 1/√3.
pub const BASE_DAMPING_RATIO: f64 = 0.577_350_269_189_625_8;

impl Default for Population {
    /// The documented ranges of the module docs.
    fn default() -> Self {
        Population {
            fitts_a: ParamRange::uniform(0.24, 0.36),
            fitts_b: ParamRange::uniform(0.57, 0.81),
            endpoint_noise: ParamRange::uniform(0.03, 0.07),
            lateral_ratio: ParamRange::uniform(0.4, 0.6),
            drift_noise: ParamRange::uniform(0.11, 0.19),
            tremor_amplitude: ParamRange::log_uniform(0.075e-3, 0.30e-3),
            tremor_frequency: ParamRange::uniform(8.0, 12.0),
            governor_gain: ParamRange::uniform(3.0, 5.0),
            governor_time: ParamRange::uniform(2.5, 3.5),
            feedback_delay: ParamRange::uniform(0.10, 0.14),
            reaction_time: ParamRange::uniform(0.20, 0.30),
            hand_mass: ParamRange::uniform(0.4, 0.6),
            hand_stiffness: ParamRange::log_uniform(120.0, 187.5),
            hand_damping_ratio: BASE_DAMPING_RATIO,
            overlap: None,
            target_margin: None,
            start_delay: None,
            provenance: None,
        }
    }
}

impl Population {
    /// The population of a name: `default` ([`Population::default`]) or
    /// `people` (fitted to the mousetrap tuning people,
    /// [`PEOPLE_POPULATION`]).
    ///
    /// # Errors
    /// [`PopulationError::Name`] for another name.
    pub fn named(name: &str) -> Result<Population, PopulationError> {
        match name {
            "default" => Ok(Population::default()),
            "people" => Population::from_json_str(PEOPLE_POPULATION),
            other => Err(PopulationError::Name(other.to_string())),
        }
    }

    /// A population from the JSON text of its file, validated.
    ///
    /// # Errors
    /// [`PopulationError::Json`] for text that is not a population, and
    /// those of [`Population::validate`].
    pub fn from_json_str(text: &str) -> Result<Population, PopulationError> {
        let p: Population =
            serde_json::from_str(text).map_err(|e| PopulationError::Json(e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// The ranges with their field names, in the order a subject's
    /// parameters are drawn, each with its place in the draw (the index
    /// into [`Population::at_quantiles`]'s quantiles); the optional ranges
    /// only when given.
    pub fn ranges(&self) -> Vec<(&'static str, ParamRange)> {
        self.indexed_ranges()
            .into_iter()
            .map(|(_, n, r, _)| (n, r))
            .collect()
    }

    fn indexed_ranges(&self) -> Vec<(usize, &'static str, ParamRange, SubjectField)> {
        let every: [(&'static str, Option<ParamRange>, SubjectField); DRAWN] = [
            ("fitts_a", Some(self.fitts_a), |s| &mut s.fitts_a),
            ("fitts_b", Some(self.fitts_b), |s| &mut s.fitts_b),
            ("endpoint_noise", Some(self.endpoint_noise), |s| {
                &mut s.endpoint_noise
            }),
            ("lateral_ratio", Some(self.lateral_ratio), |s| {
                &mut s.lateral_ratio
            }),
            ("drift_noise", Some(self.drift_noise), |s| {
                &mut s.drift_noise
            }),
            ("tremor_amplitude", Some(self.tremor_amplitude), |s| {
                &mut s.tremor_amplitude
            }),
            ("tremor_frequency", Some(self.tremor_frequency), |s| {
                &mut s.tremor_frequency
            }),
            ("governor_gain", Some(self.governor_gain), |s| {
                &mut s.governor_gain
            }),
            ("governor_time", Some(self.governor_time), |s| {
                &mut s.governor_time
            }),
            ("feedback_delay", Some(self.feedback_delay), |s| {
                &mut s.feedback_delay
            }),
            ("reaction_time", Some(self.reaction_time), |s| {
                &mut s.reaction_time
            }),
            ("hand_mass", Some(self.hand_mass), |s| &mut s.hand_mass),
            ("hand_stiffness", Some(self.hand_stiffness), |s| {
                &mut s.hand_stiffness
            }),
            ("overlap", self.overlap, |s| &mut s.overlap),
            ("target_margin", self.target_margin, |s| {
                &mut s.target_margin
            }),
            ("start_delay", self.start_delay, |s| &mut s.start_delay),
        ];
        every
            .into_iter()
            .enumerate()
            .filter_map(|(i, (name, r, field))| r.map(|r| (i, name, r, field)))
            .collect()
    }

    /// The subject named `name` whose drawn parameters sit at quantiles `u`
    /// (in draw order, each in [0, 1]; an optional range not given leaves
    /// its quantile unused); the others are [`Subject::base`]'s.
    pub fn at_quantiles(&self, name: &str, u: &[f64; DRAWN]) -> Subject {
        let mut s = Subject::base(name);
        for (i, _, r, field) in self.indexed_ranges() {
            *field(&mut s) = r.quantile(u[i]);
        }
        s.hand_damping = 2.0 * self.hand_damping_ratio * math::sqrt(s.hand_stiffness * s.hand_mass);
        s
    }

    /// Checks that every range is well formed and that every subject the
    /// ranges allow is valid ([`Subject::validate`]).
    ///
    /// # Errors
    /// [`PopulationError::Range`] for a malformed range or damping ratio,
    /// [`PopulationError::Subject`] when a corner of the ranges gives an
    /// invalid subject.
    pub fn validate(&self) -> Result<(), PopulationError> {
        for (field, r) in self.ranges() {
            r.check(field)?;
        }
        if !(self.hand_damping_ratio.is_finite() && self.hand_damping_ratio >= 0.0) {
            return Err(PopulationError::Range {
                field: "hand_damping_ratio",
                message: format!("must be >= 0 (got {})", self.hand_damping_ratio),
            });
        }
        for device in self.provenance.iter().flat_map(|p| &p.devices) {
            let positive = |x: f64| x.is_finite() && x > 0.0;
            if !(positive(device.peak_speed_mps) && positive(device.movement_time_s)) {
                return Err(PopulationError::Range {
                    field: "provenance.devices",
                    message: format!("{}: speed and time must be finite and > 0", device.name),
                });
            }
        }
        // Every check of Subject::validate bounds one parameter, and the
        // damping grows with both stiffness and mass, so the all-low and
        // all-high corners bound every subject the ranges allow.
        self.at_quantiles("lowest", &[0.0; DRAWN]).validate()?;
        self.at_quantiles("highest", &[1.0; DRAWN]).validate()?;
        Ok(())
    }

    /// Subject `index` (from 0) of the draw with `seed`, named
    /// `new subject {index + 1}`.
    ///
    /// # Errors
    /// As [`Population::validate`].
    pub fn subject(&self, seed: u64, index: usize) -> Result<Subject, PopulationError> {
        self.validate()?;
        Ok(self.draw_one(seed, index))
    }

    /// `n` subjects drawn with `seed` (module docs, "Determinism").
    ///
    /// # Errors
    /// As [`Population::validate`].
    pub fn draw(&self, seed: u64, n: usize) -> Result<Vec<Subject>, PopulationError> {
        self.validate()?;
        Ok((0..n).map(|i| self.draw_one(seed, i)).collect())
    }

    fn draw_one(&self, seed: u64, index: usize) -> Subject {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index as u64);
        let mut u = [0.0; DRAWN];
        for q in &mut u {
            *q = rng.random::<f64>();
        }
        self.at_quantiles(&format!("new subject {}", index + 1), &u)
    }
}

/// The parameter of a subject a range sets.
type SubjectField = fn(&mut Subject) -> &mut f64;

impl Subject {
    /// `n` new subjects drawn with `seed` from the default [`Population`]
    /// (module docs of [`crate::population`]).
    pub fn population(seed: u64, n: usize) -> Vec<Subject> {
        let population = Population::default();
        // The default ranges validate (tested), so the draw cannot fail.
        (0..n).map(|i| population.draw_one(seed, i)).collect()
    }
}
