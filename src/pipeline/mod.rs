//! The staged pipeline: stages are pure functions over an in-memory [`Session`] and the products
//! of earlier stages. Each declares what it needs and what it produces, so the runner can order
//! the requested stages and refuse with a precise message when an input is missing.

pub mod config;
pub(crate) mod inputs;
pub mod products;

use std::fmt;

pub use config::{Config, ConfigError, Section, StageName};
pub use inputs::{InputFile, StageInputs};
pub use products::Derived;

use crate::session::Session;

/// Something a stage consumes or produces: a raw channel of the session or a derived series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Product {
    /// Raw marker trajectories (`/markers`).
    Markers,
    /// Measured force plates (`/forceplate/<n>`).
    ForcePlates,
    /// Raw analog channels (`/analog/<name>`).
    Analogs,
    /// Gap-filled, low-pass filtered markers (`/kinematics/markers`).
    FilteredMarkers,
    /// Joint centres (`/kinematics/joints`).
    JointCentres,
    /// Segment poses (`/kinematics/segments`).
    Segments,
    /// Joint angles (`/kinematics/angles`).
    JointAngles,
    /// Net joint loads (`/kinetics/joints`).
    JointLoads,
    /// EMG linear envelopes (`/emg/envelope`).
    EmgEnvelope,
    /// Touch-down and toe-off from kinematics (`/gait/events`).
    GaitEvents,
    /// Ground reactions from kinematics alone (`/grf/estimated/left|right`).
    EstimatedGrf,
    /// Strides, spatio-temporal parameters and cycle curves (`/gait/cycles`).
    GaitCycles,
    /// Muscle forces per sharing model (`/muscles/force/<model>`).
    MuscleForces,
    /// Muscle activations from the Hill inverse (`/muscles/activation/<model>`).
    MuscleActivations,
    /// Per-muscle fatigue state (`/fatigue/<model>`).
    Fatigue,
    /// The subject's body mass: the session's, `subject.body_mass_kg`, or the estimate `process`
    /// makes from the plates before the stages.
    BodyMass,
}

impl Product {
    /// How a person would call it in an error message.
    pub fn describe(self) -> &'static str {
        match self {
            Product::Markers => "marker trajectories",
            Product::ForcePlates => "force plates",
            Product::Analogs => "analog channels",
            Product::FilteredMarkers => "filtered markers",
            Product::JointCentres => "joint centres",
            Product::Segments => "segment poses",
            Product::JointAngles => "joint angles",
            Product::JointLoads => "joint moments",
            Product::EmgEnvelope => "EMG envelopes",
            Product::GaitEvents => "gait events",
            Product::EstimatedGrf => "estimated ground reactions",
            Product::GaitCycles => "gait cycles",
            Product::MuscleForces => "muscle forces",
            Product::MuscleActivations => "muscle activations",
            Product::Fatigue => "muscle fatigue states",
            Product::BodyMass => "the subject's body mass",
        }
    }

    /// The products the session (not a stage) provides.
    pub const SESSION: [Product; 4] = [Product::Markers, Product::ForcePlates, Product::Analogs, Product::BodyMass];

    /// Whether the raw session provides this product.
    pub fn in_session(self, s: &Session) -> bool {
        match self {
            Product::Markers => s.markers().is_some_and(|m| m.frames() > 0),
            Product::ForcePlates => !s.force_plates.is_empty(),
            Product::Analogs => !s.analogs.is_empty(),
            Product::BodyMass => s.meta.subject.body_mass.is_some_and(|m| m.is_finite() && m > 0.0),
            _ => false,
        }
    }
}

impl fmt::Display for Product {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.describe())
    }
}

/// What a stage adds: new products, and remarks for the person reading the output.
#[derive(Debug, Default)]
pub struct StageOutput {
    pub derived: Derived,
    /// Problems that did not stop the stage (shown on stderr and stored in the provenance).
    pub warnings: Vec<String>,
    /// What the stage did that a reader should know (e.g. how many gaps it filled).
    pub notes: Vec<String>,
}

/// Why a stage failed.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error("stage `{stage}`: {what}")]
    Failed { stage: &'static str, what: String },
    /// An input the stage needs is not usable for this session (e.g. no foot segment among the
    /// segments); a missing product is the runner's to report (see [`run`]).
    #[error("stage `{stage}`: {what}")]
    MissingInput { stage: &'static str, what: String },
}

impl StageError {
    /// A product the stage declares in [`Stage::needs`] is absent from `derived` although the
    /// runner checked it: a bug of the runner, reported as such.
    pub fn not_provided(stage: &'static str, product: Product) -> Self {
        StageError::Failed { stage, what: format!("{product} missing although declared as needed (runner bug)") }
    }
}

/// One processing step.
pub trait Stage: Sync {
    fn name(&self) -> &'static str;
    /// One-line description for `--help` and errors.
    fn about(&self) -> &'static str;
    fn needs(&self) -> &'static [Product];
    fn produces(&self) -> &'static [Product];
    /// The configuration sections the stage reads: the provenance records exactly these with the
    /// stage's run.
    fn reads(&self) -> &'static [Section];
    /// Optional inputs: the stage runs without them, but after any requested stage that produces
    /// one (e.g. `kinetics` uses the GRF estimate where a foot is off the plates).
    fn uses(&self) -> &'static [Product] {
        &[]
    }
    /// Runs over the session, the products of earlier stages and the external files loaded
    /// before the run (the stage does no I/O).
    fn run(
        &self,
        session: &Session,
        derived: &Derived,
        inputs: &StageInputs,
        config: &Config,
    ) -> Result<StageOutput, StageError>;
}

impl fmt::Debug for dyn Stage + '_ {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Stage({})", self.name())
    }
}

/// Why a pipeline could not be planned or run.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("unknown stage `{name}`; stages: {known}")]
    UnknownStage { name: String, known: String },
    #[error("stage `{stage}` needs {needs}: enable stage `{provider}`")]
    NeedsStage { stage: &'static str, needs: Product, provider: &'static str },
    #[error("stage `{stage}` needs {needs}, which this session does not have")]
    NeedsData { stage: &'static str, needs: Product },
    /// A stage ran (or was skipped) without making a product it declares, and a later stage
    /// needs it.
    #[error("stage `{stage}` needs {needs}, which stage `{provider}` did not produce")]
    NotProduced { stage: &'static str, needs: Product, provider: &'static str },
    #[error(transparent)]
    Stage(#[from] StageError),
}

/// Orders `requested` stage names so that every stage runs after the stages producing what it
/// needs; refuses with the first missing input.
pub fn plan<'a>(
    requested: &[StageName],
    registry: &[&'a dyn Stage],
    session: &Session,
) -> Result<Vec<&'a dyn Stage>, PipelineError> {
    let mut pending = Vec::new();
    for name in requested {
        let stage = registry.iter().find(|s| s.name() == name.as_str()).ok_or_else(|| PipelineError::UnknownStage {
            name: name.to_string(),
            known: registry.iter().map(|s| s.name()).collect::<Vec<_>>().join(", "),
        })?;
        if !pending.iter().any(|s: &&dyn Stage| s.name() == stage.name()) {
            pending.push(*stage);
        }
    }
    let mut available: Vec<Product> = Product::SESSION.into_iter().filter(|p| p.in_session(session)).collect();
    let mut order = Vec::new();
    while !pending.is_empty() {
        let ready = pending.iter().position(|s| {
            s.needs().iter().all(|n| available.contains(n))
                && !s.uses().iter().any(|u| pending.iter().any(|q| q.name() != s.name() && q.produces().contains(u)))
        });
        match ready {
            Some(i) => {
                let s = pending.remove(i);
                available.extend_from_slice(s.produces());
                order.push(s);
            }
            None => {
                let stage = pending[0];
                let missing = stage.needs().iter().copied().find(|n| !available.contains(n));
                let Some(needs) = missing else { break };
                // Blame the requested stage whose missing input no pending stage will produce.
                return Err(match registry.iter().find(|s| s.produces().contains(&needs)) {
                    Some(p) if !pending.iter().any(|q| q.name() == p.name()) => {
                        PipelineError::NeedsStage { stage: stage.name(), needs, provider: p.name() }
                    }
                    _ => PipelineError::NeedsData { stage: stage.name(), needs },
                });
            }
        }
    }
    Ok(order)
}

/// The result of running the stages.
#[derive(Debug, Default)]
pub struct PipelineRun {
    pub derived: Derived,
    /// Stage names in the order they ran.
    pub stages: Vec<&'static str>,
    pub warnings: Vec<String>,
    pub notes: Vec<String>,
}

/// Plans and runs the configured stages over `session`, with no external inputs.
pub fn run(session: &Session, config: &Config, registry: &[&dyn Stage]) -> Result<PipelineRun, PipelineError> {
    run_with(session, &StageInputs::default(), config, registry)
}

/// Plans and runs the configured stages over `session`, with the external files `inputs` (loaded
/// by the caller: stages do no I/O).
///
/// Stages named by the configuration (`Config::stages` set) must run: a stage that cannot is an
/// error. With the default list, such a stage is skipped with a warning saying why, so one
/// configuration serves sessions with and without force plates. After each stage the runner
/// checks that it made what it declares ([`Stage::produces`]); a stage needing a product that
/// an earlier stage did not make (or a skipped stage could not) is skipped with one message
/// naming the product and that stage.
pub fn run_with(
    session: &Session,
    inputs: &StageInputs,
    config: &Config,
    registry: &[&dyn Stage],
) -> Result<PipelineRun, PipelineError> {
    run_requested(session, inputs, config, registry, config.stage_list(), config.stages.is_some(), None)
}

/// The output of one stage run on its own before the pipeline ([`run_alone`]), which
/// [`run_with_prior`] takes instead of running that stage again.
pub(crate) struct PriorOutput {
    stage: &'static str,
    output: StageOutput,
}

impl PriorOutput {
    /// The stage's products.
    pub(crate) fn derived(&self) -> &Derived {
        &self.output.derived
    }
}

/// Runs stage `name` of `registry` alone over `session` with `config`, when it needs nothing but
/// what the session holds (as the first stage of a run would see it: no earlier products); `None`
/// when it needs more, is not in the registry or fails. A stage is a pure function of the session,
/// the inputs and the configuration it reads, so [`run_with_prior`] over a session that differs
/// only in what this stage does not read gets from it exactly what running the stage there gives.
pub(crate) fn run_alone(
    session: &Session,
    inputs: &StageInputs,
    config: &Config,
    registry: &[&dyn Stage],
    name: StageName,
) -> Option<PriorOutput> {
    let stage = registry.iter().find(|s| s.name() == name.as_str())?;
    if !stage.needs().iter().all(|p| p.in_session(session)) {
        return None;
    }
    let output = stage.run(session, &Derived::default(), inputs, config).ok()?;
    Some(PriorOutput { stage: stage.name(), output })
}

/// [`run_with`], taking `prior`'s output for its stage instead of running that stage (the caller
/// guarantees it is what the stage gives on this session, inputs and configuration).
pub(crate) fn run_with_prior(
    session: &Session,
    inputs: &StageInputs,
    config: &Config,
    registry: &[&dyn Stage],
    prior: Option<PriorOutput>,
) -> Result<PipelineRun, PipelineError> {
    run_requested(session, inputs, config, registry, config.stage_list(), config.stages.is_some(), prior)
}

/// [`run_with`] of the stages `requested`; `strict`: each must run.
fn run_requested(
    session: &Session,
    inputs: &StageInputs,
    config: &Config,
    registry: &[&dyn Stage],
    mut requested: Vec<StageName>,
    strict: bool,
    mut prior: Option<PriorOutput>,
) -> Result<PipelineRun, PipelineError> {
    let mut out = PipelineRun::default();
    let order = loop {
        match plan(&requested, registry, session) {
            Ok(order) => break order,
            Err(PipelineError::NeedsData { stage, needs }) if !strict => {
                out.warnings.push(format!("{stage}: skipped: needs {needs}, which this session does not have"));
                requested.retain(|s| s.as_str() != stage);
            }
            Err(PipelineError::NeedsStage { stage, needs, provider }) if !strict => {
                out.warnings.push(format!("{stage}: skipped: needs {needs} from stage `{provider}`"));
                requested.retain(|s| s.as_str() != stage);
            }
            Err(e) => return Err(e),
        }
    };
    // Products declared by a stage that ran (or was skipped) without making them, and that stage.
    let mut not_made: Vec<(Product, &'static str)> = Vec::new();
    let present = |p: Product, d: &Derived| d.has(p) || p.in_session(session);
    for stage in order {
        if let Some((needs, provider)) = stage
            .needs()
            .iter()
            .filter(|&&p| !present(p, &out.derived))
            .find_map(|&p| not_made.iter().find(|(q, _)| *q == p).copied())
        {
            let e = PipelineError::NotProduced { stage: stage.name(), needs, provider };
            if strict {
                return Err(e);
            }
            out.warnings
                .push(format!("{}: skipped: needs {needs}, which stage `{provider}` did not produce", stage.name()));
            not_made.extend(stage.produces().iter().map(|&p| (p, stage.name())));
            continue;
        }
        let ran = match prior.take_if(|p| p.stage == stage.name()) {
            Some(p) => Ok(p.output),
            None => stage.run(session, &out.derived, inputs, config),
        };
        let o = match ran {
            Ok(o) => o,
            Err(StageError::MissingInput { stage: name, what }) if !strict => {
                out.warnings.push(format!("{name}: skipped: {what}"));
                not_made.extend(stage.produces().iter().map(|&p| (p, stage.name())));
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        out.derived.absorb(o.derived);
        out.warnings.extend(o.warnings.into_iter().map(|w| format!("{}: {w}", stage.name())));
        out.notes.extend(o.notes.into_iter().map(|n| format!("{}: {n}", stage.name())));
        out.stages.push(stage.name());
        not_made.extend(stage.produces().iter().filter(|&&p| !out.derived.has(p)).map(|&p| (p, stage.name())));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::PointSeries;

    struct Fake(&'static str, &'static [Product], &'static [Product]);
    impl Stage for Fake {
        fn name(&self) -> &'static str {
            self.0
        }
        fn about(&self) -> &'static str {
            "test stage"
        }
        fn needs(&self) -> &'static [Product] {
            self.1
        }
        fn produces(&self) -> &'static [Product] {
            self.2
        }
        fn reads(&self) -> &'static [Section] {
            &[]
        }
        fn run(&self, _: &Session, _: &Derived, _: &StageInputs, _: &Config) -> Result<StageOutput, StageError> {
            // Makes filtered markers when it declares them, nothing else (`checks_what_stages_produce`).
            let mut derived = Derived::default();
            if self.2.contains(&Product::FilteredMarkers) && self.0 != "lazy" {
                let time = crate::session::TimeBase::new(crate::units::Hz(100.0), crate::units::Seconds(0.0), 3);
                let kind = crate::session::PointKind::Markers;
                derived.filtered_markers = Some(PointSeries::new_invalid(kind, time, vec!["A".into()], "m"));
            }
            Ok(StageOutput { derived, ..StageOutput::default() })
        }
    }

    const KIN: Fake = Fake("kinematics", &[Product::Markers], &[Product::JointCentres, Product::Segments]);
    const KINETICS: Fake = Fake("kinetics", &[Product::Segments, Product::ForcePlates], &[Product::JointLoads]);

    fn session_with(markers: bool, plates: bool) -> Session {
        use crate::session::*;
        use crate::units::*;
        let mut s = Session::default();
        if markers {
            s.points.push(PointSeries::new_invalid(
                PointKind::Markers,
                TimeBase::new(Hz(100.0), Seconds(0.0), 3),
                vec!["A".into()],
                "m",
            ));
        }
        if plates {
            s.force_plates.push(ForcePlate {
                name: "1".into(),
                plate_type: 2,
                corners: None,
                time: TimeBase::new(Hz(1000.0), Seconds(0.0), 0),
                force: vec![],
                moment: vec![],
                cop: vec![],
                free_moment: vec![],
                valid: vec![],
                cop_valid: vec![],
            });
        }
        s
    }

    #[test]
    fn orders_by_dependencies() {
        let reg: [&dyn Stage; 2] = [&KIN, &KINETICS];
        let order = plan(&[StageName::Kinetics, StageName::Kinematics], &reg, &session_with(true, true)).unwrap();
        let names: Vec<_> = order.iter().map(|s| s.name()).collect();
        assert_eq!(names, ["kinematics", "kinetics"]);
    }

    struct Uses;
    impl Stage for Uses {
        fn name(&self) -> &'static str {
            "kinetics"
        }
        fn about(&self) -> &'static str {
            "test stage"
        }
        fn needs(&self) -> &'static [Product] {
            &[Product::Segments]
        }
        fn produces(&self) -> &'static [Product] {
            &[Product::JointLoads]
        }
        fn uses(&self) -> &'static [Product] {
            &[Product::EstimatedGrf]
        }
        fn reads(&self) -> &'static [Section] {
            &[]
        }
        fn run(&self, _: &Session, _: &Derived, _: &StageInputs, _: &Config) -> Result<StageOutput, StageError> {
            Ok(StageOutput::default())
        }
    }

    #[test]
    fn optional_inputs_order_but_do_not_require() {
        const GRF: Fake = Fake("grf_estimate", &[Product::Segments], &[Product::EstimatedGrf]);
        let reg: [&dyn Stage; 3] = [&KIN, &Uses, &GRF];
        let s = session_with(true, false);
        let names =
            |req: &[StageName]| -> Vec<&str> { plan(req, &reg, &s).unwrap().iter().map(|s| s.name()).collect() };
        use StageName::{GrfEstimate as G, Kinematics as K, Kinetics as T};
        assert_eq!(names(&[T, G, K]), ["kinematics", "grf_estimate", "kinetics"]);
        assert_eq!(names(&[T, K]), ["kinematics", "kinetics"]);
    }

    #[test]
    fn names_the_missing_stage_or_data() {
        let reg: [&dyn Stage; 2] = [&KIN, &KINETICS];
        let e = plan(&[StageName::Kinetics], &reg, &session_with(true, true)).unwrap_err();
        assert_eq!(e.to_string(), "stage `kinetics` needs segment poses: enable stage `kinematics`");
        let e = plan(&[StageName::Kinematics, StageName::Kinetics], &reg, &session_with(true, false)).unwrap_err();
        assert_eq!(e.to_string(), "stage `kinetics` needs force plates, which this session does not have");
        let e = plan(&[StageName::Muscles], &reg, &session_with(true, true)).unwrap_err();
        assert_eq!(e.to_string(), "unknown stage `muscles`; stages: kinematics, kinetics");
    }

    /// A stage that runs without making a product it declares: its dependents are skipped with
    /// one message naming the product and the stage (the default list), or the run fails with it
    /// (stages named), and the dependents of a skipped stage likewise.
    #[test]
    fn checks_what_stages_produce() {
        const LAZY: Fake = Fake("lazy", &[Product::Markers], &[Product::FilteredMarkers]);
        const FILTER: Fake = Fake("kinematics", &[Product::Markers], &[Product::FilteredMarkers]);
        const DYN: Fake = Fake("kinetics", &[Product::FilteredMarkers], &[Product::JointLoads]);
        const MUS: Fake = Fake("muscles", &[Product::JointLoads], &[Product::MuscleForces]);
        // `lazy` stands in for kinematics (the registry is searched by name).
        struct Named(Fake, &'static str);
        impl Stage for Named {
            fn name(&self) -> &'static str {
                self.1
            }
            fn about(&self) -> &'static str {
                "test stage"
            }
            fn needs(&self) -> &'static [Product] {
                self.0.needs()
            }
            fn produces(&self) -> &'static [Product] {
                self.0.produces()
            }
            fn reads(&self) -> &'static [Section] {
                &[]
            }
            fn run(&self, s: &Session, d: &Derived, i: &StageInputs, c: &Config) -> Result<StageOutput, StageError> {
                self.0.run(s, d, i, c)
            }
        }
        let kin = Named(LAZY, "kinematics");
        let reg: [&dyn Stage; 3] = [&kin, &DYN, &MUS];
        let s = session_with(true, false);
        let config = Config::default();
        let all = [StageName::Kinematics, StageName::Kinetics, StageName::Muscles];
        let go = |reg: &[&dyn Stage], strict| {
            run_requested(&s, &StageInputs::default(), &config, reg, all.to_vec(), strict, None)
        };
        let run = go(&reg, false).unwrap();
        assert_eq!(run.stages, ["kinematics"]);
        assert_eq!(
            run.warnings,
            [
                "kinetics: skipped: needs filtered markers, which stage `kinematics` did not produce",
                "muscles: skipped: needs joint moments, which stage `kinetics` did not produce",
            ]
        );
        let e = go(&reg, true).unwrap_err();
        assert_eq!(e.to_string(), "stage `kinetics` needs filtered markers, which stage `kinematics` did not produce");
        // A stage that makes what it declares lets its dependents run; `kinetics` here makes no
        // joint moments, which `muscles` needs.
        let reg: [&dyn Stage; 3] = [&FILTER, &DYN, &MUS];
        let run = go(&reg, false).unwrap();
        assert_eq!(run.stages, ["kinematics", "kinetics"]);
        assert_eq!(run.warnings, ["muscles: skipped: needs joint moments, which stage `kinetics` did not produce"]);
    }
}
