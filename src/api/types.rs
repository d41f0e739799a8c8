//! Request and response types of the job routes.

use super::error::Problem;
use super::model_dto::{InitialDto, ModelDto, TouchdownDto};
use crate::jobs::{JobKind, JobRecord, JobStatus};
use crate::model::{Summary, Trajectory};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

/// Limits (documented in the README and the spec).
pub mod limits {
    /// Most strides in one simulation.
    pub const MAX_STRIDES: u32 = 20_000;
    /// Highest trajectory sample rate (Hz).
    pub const MAX_SAMPLE_HZ: f64 = 10_000.0;
    /// Most trajectory samples kept (the rest are cut, `trajectory_truncated`).
    pub const MAX_SAMPLES: usize = 200_000;
    /// Tolerance range (relative).
    pub const MIN_TOLERANCE: f64 = 1e-13;
    pub const MAX_TOLERANCE: f64 = 1e-3;
    /// `Prefer: wait=N` at most (s).
    pub const MAX_WAIT_S: u64 = 60;
}

/// A job kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum KindDto {
    Simulation,
    FixedPoint,
    Sweep,
    Continuation,
    Basin,
    PoleDesign,
}

impl From<JobKind> for KindDto {
    fn from(k: JobKind) -> Self {
        match k {
            JobKind::Simulation => KindDto::Simulation,
            JobKind::FixedPoint => KindDto::FixedPoint,
            JobKind::Sweep => KindDto::Sweep,
            JobKind::Continuation => KindDto::Continuation,
            JobKind::Basin => KindDto::Basin,
            JobKind::PoleDesign => KindDto::PoleDesign,
        }
    }
}
impl From<KindDto> for JobKind {
    fn from(k: KindDto) -> Self {
        match k {
            KindDto::Simulation => JobKind::Simulation,
            KindDto::FixedPoint => JobKind::FixedPoint,
            KindDto::Sweep => JobKind::Sweep,
            KindDto::Continuation => JobKind::Continuation,
            KindDto::Basin => JobKind::Basin,
            KindDto::PoleDesign => JobKind::PoleDesign,
        }
    }
}

/// A job status.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum StatusDto {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl From<JobStatus> for StatusDto {
    fn from(s: JobStatus) -> Self {
        match s {
            JobStatus::Queued => StatusDto::Queued,
            JobStatus::Running => StatusDto::Running,
            JobStatus::Succeeded => StatusDto::Succeeded,
            JobStatus::Failed => StatusDto::Failed,
            JobStatus::Cancelled => StatusDto::Cancelled,
        }
    }
}
impl From<StatusDto> for JobStatus {
    fn from(s: StatusDto) -> Self {
        match s {
            StatusDto::Queued => JobStatus::Queued,
            StatusDto::Running => JobStatus::Running,
            StatusDto::Succeeded => JobStatus::Succeeded,
            StatusDto::Failed => JobStatus::Failed,
            StatusDto::Cancelled => JobStatus::Cancelled,
        }
    }
}

/// A job.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct JobDto {
    /// Random UUID.
    pub id: String,
    pub kind: KindDto,
    pub status: StatusDto,
    /// In [0, 1].
    pub progress: f64,
    /// RFC 3339.
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// The request as understood, with defaults filled in.
    #[schema(value_type = Object)]
    pub request: Value,
    /// The result of a succeeded job (its shape depends on `kind`); always null in
    /// `GET /v1/jobs` listings (get the job for it).
    #[schema(value_type = Option<Object>)]
    pub result: Option<Value>,
    /// Why a job failed or was cancelled.
    pub error: Option<Problem>,
}

impl From<JobRecord> for JobDto {
    fn from(r: JobRecord) -> Self {
        JobDto {
            id: r.id,
            kind: r.kind.into(),
            status: r.status.into(),
            progress: r.progress,
            created_at: r.created_at,
            started_at: r.started_at,
            finished_at: r.finished_at,
            request: r.request,
            result: r.result,
            error: r.error.and_then(|e| serde_json::from_value(e).ok()),
        }
    }
}

/// A page of jobs, newest first.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct JobPage {
    pub jobs: Vec<JobDto>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

/// The integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema, Default)]
#[serde(rename_all = "snake_case")]
pub enum MethodDto {
    /// Dormand–Prince 8(5,3) (default).
    #[default]
    Dop853,
    /// Dormand–Prince 5(4).
    Dopri5,
}

/// `POST /v1/simulations`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulationRequest {
    /// The model; unset fields come from the preset.
    pub model: Option<ModelDto>,
    /// The first touchdown (default: chapter 4.1, 3 m/s at 10.6°).
    pub initial: Option<InitialDto>,
    /// Strides to simulate, 1–20000. Default 20.
    #[schema(minimum = 1, maximum = 20000)]
    #[serde(default, deserialize_with = "int::opt_u32")]
    pub strides: Option<u32>,
    /// Strides at the end that the summary covers, 1–`strides`. Default min(10, strides).
    #[schema(minimum = 1, maximum = 20000)]
    #[serde(default, deserialize_with = "int::opt_u32")]
    pub measure_strides: Option<u32>,
    /// Trajectory sample rate (Hz), 0–10000; 0 or unset: no trajectory. At most
    /// 200000 samples are kept.
    #[schema(minimum = 0.0, maximum = 10000.0)]
    pub sample_hz: Option<f64>,
    /// Relative tolerance of the integrator, 1e-13–1e-3. Default 1e-9.
    #[schema(minimum = 1e-13, maximum = 1e-3)]
    pub tolerance: Option<f64>,
    /// The integrator. Default `dop853`.
    pub method: Option<MethodDto>,
    /// Which strides the trajectory covers: `all` (default) or `measured` (the last
    /// `measure_strides`).
    pub trajectory: Option<TrajectoryWindow>,
}

/// Which strides a sampled trajectory covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema, Default)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryWindow {
    #[default]
    All,
    Measured,
}

/// How a run ended.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct OutcomeDto {
    /// `completed` or `fell`.
    pub status: String,
    /// Why it fell (`apex_below_touchdown`, `body_on_ground`, `moving_backwards`,
    /// `no_liftoff`, `no_touchdown`, `non_finite_state`, `solver_failure`); null when completed.
    pub reason: Option<String>,
    /// The reason in words.
    pub detail: Option<String>,
    /// When it ended (s).
    pub time: f64,
    /// The stride in which it fell, or the strides completed.
    pub stride: u32,
}

/// One stride.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct StrideDto {
    /// 0-based.
    pub index: u32,
    /// The touchdown state that starts it.
    pub touchdown: TouchdownDto,
    /// Touchdown time (s).
    pub t_touchdown: f64,
    /// Lift-off time (s).
    pub t_liftoff: f64,
    /// Touchdown to touchdown (s).
    pub duration: f64,
    /// Touchdown to lift-off (s).
    pub stance_duration: f64,
    /// Horizontal distance (m).
    pub length: f64,
    /// length / duration (m/s).
    pub avg_speed: f64,
    /// Largest force of the load on the body (N).
    pub peak_load_force: f64,
    /// Smallest force of the load on the body (N).
    pub min_load_force: f64,
}

/// Summary metrics over the measured strides (or the periodic orbit).
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct SummaryDto {
    /// Average horizontal speed (m/s).
    pub avg_speed: f64,
    /// Stride frequency (Hz).
    pub stride_frequency_hz: f64,
    /// Stride frequency (rad/s).
    pub stride_frequency_rad_s: f64,
    /// Mean stride length (m).
    pub stride_length: f64,
    /// Mean stance duration (s).
    pub stance_duration: f64,
    /// Half peak-to-peak body height (m).
    pub body_amplitude: f64,
    /// Half peak-to-peak load height (m).
    pub load_amplitude: f64,
    /// Largest force of the load on the body (N).
    pub peak_load_force: f64,
    /// Smallest force of the load on the body (N).
    pub min_load_force: f64,
    /// Mean hip power over stance (W).
    pub stance_power_mean: f64,
    /// Mean hip power over the stride (W).
    pub stride_power_mean: f64,
    /// Largest hip torque (N·m).
    pub hip_torque_max: f64,
    /// RMS hip torque over stance (N·m).
    pub hip_torque_rms: f64,
}

impl From<Summary> for SummaryDto {
    fn from(s: Summary) -> Self {
        SummaryDto {
            avg_speed: s.avg_speed,
            stride_frequency_hz: s.stride_frequency_hz,
            stride_frequency_rad_s: s.stride_frequency_rad_s,
            stride_length: s.stride_length,
            stance_duration: s.stance_duration,
            body_amplitude: s.body_amplitude,
            load_amplitude: s.load_amplitude,
            peak_load_force: s.peak_load_force,
            min_load_force: s.min_load_force,
            stance_power_mean: s.stance_power_mean,
            stride_power_mean: s.stride_power_mean,
            hip_torque_max: s.hip_torque_max,
            hip_torque_rms: s.hip_torque_rms,
        }
    }
}

/// A sampled trajectory, one array per column (SI units).
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct TrajectoryDto {
    /// Time (s).
    pub t: Vec<f64>,
    /// Body position (m).
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Body velocity (m/s).
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    /// Load height (m) and velocity (m/s).
    pub load_y: Vec<f64>,
    pub load_vy: Vec<f64>,
    /// Force of the load on the body (N).
    pub load_force: Vec<f64>,
    /// Hip torque (N·m).
    pub hip_torque: Vec<f64>,
    /// `stance` or `flight`.
    pub phase: Vec<String>,
}

impl From<Trajectory> for TrajectoryDto {
    fn from(t: Trajectory) -> Self {
        TrajectoryDto {
            t: t.t,
            x: t.x,
            y: t.y,
            vx: t.vx,
            vy: t.vy,
            load_y: t.load_y,
            load_vy: t.load_vy,
            load_force: t.load_force,
            hip_torque: t.hip_torque,
            phase: t.phase.into_iter().map(String::from).collect(),
        }
    }
}

/// The result of a simulation job.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct SimulationResult {
    pub outcome: OutcomeDto,
    pub strides: Vec<StrideDto>,
    /// Over the last `measure_strides` completed strides; null if none completed.
    pub summary: Option<SummaryDto>,
    /// Present when `sample_hz` > 0.
    pub trajectory: Option<TrajectoryDto>,
    /// Whether the trajectory hit the sample cap.
    pub trajectory_truncated: bool,
}

/// A preset.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct PresetDto {
    /// The name to put in `model.preset`.
    pub name: String,
    /// Where in the thesis it comes from.
    pub source: String,
    /// Its parameters.
    pub model: ModelDto,
}

/// `GET /healthz`, `GET /readyz`.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// `ok`, or what is wrong.
    pub status: String,
}

/// The Jacobian method for multipliers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema, Default)]
#[serde(rename_all = "snake_case")]
pub enum JacobianDto {
    /// Central differences with steps from the tolerance (default).
    #[default]
    Central,
    /// The thesis's forward difference with perturbation 0.01 (m/s, degrees, m, m/s).
    ThesisForward,
    /// Exact: the variational equations integrated with the state, with saltation
    /// matrices at lift-off and touchdown.
    Variational,
}

/// `POST /v1/fixed-points`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FixedPointRequest {
    /// The model; unset fields come from the preset.
    pub model: Option<ModelDto>,
    /// The starting guess (default: chapter 4.1).
    pub initial: Option<InitialDto>,
    /// Period to solve for, 1–16; unset: detected.
    #[schema(minimum = 1, maximum = 16)]
    #[serde(default, deserialize_with = "int::opt_u32")]
    pub period: Option<u32>,
    /// Relative tolerance of the integrator, 1e-13–1e-6. Default 1e-10.
    #[schema(minimum = 1e-13, maximum = 1e-6)]
    pub tolerance: Option<f64>,
    /// Strides iterated before Newton, 0–5000. Default 200.
    #[schema(minimum = 0, maximum = 5000)]
    #[serde(default, deserialize_with = "int::opt_u32")]
    pub settle_strides: Option<u32>,
    /// How the Jacobian is taken. Default `central`.
    pub jacobian: Option<JacobianDto>,
}

/// A multiplier (eigenvalue of the return map's Jacobian).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, ToSchema)]
pub struct EigenvalueDto {
    pub re: f64,
    pub im: f64,
    pub modulus: f64,
}

/// The result of a fixed-point job.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct FixedPointResult {
    /// Whether `|Pᵏ(z) − z|∞` fell below the tolerance.
    pub converged: bool,
    /// Strides per period.
    pub period: u32,
    /// The fixed point (or the last iterate when not converged).
    pub fixed_point: TouchdownDto,
    /// `|Pᵏ(z) − z|∞` (null when the gait fell).
    pub residual: Option<f64>,
    /// Settling strides plus Newton iterations.
    pub iterations: u32,
    /// Jacobian of `Pᵏ` in `[v (m/s), δ (rad), y_u (m), ẏ_u (m/s)]` (2×2 for the single-mass model).
    pub jacobian: Vec<Vec<f64>>,
    /// Multipliers, largest modulus first.
    pub eigenvalues: Vec<EigenvalueDto>,
    /// Largest modulus (null if not computed).
    pub max_modulus: Option<f64>,
    /// max modulus < 1 (false in the conservative limit, see `stability`).
    pub stable: bool,
    /// `stable`, `unstable`, or `neutral` (the conservative limit: τ = 0, c = 0, B = 0 or no load).
    pub stability: String,
    /// How the search ended: `completed`, or `fell` with the reason.
    pub outcome: OutcomeDto,
    /// Metrics over one period of the orbit.
    pub summary: Option<SummaryDto>,
}

/// A parameter range.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SpanDto {
    pub start: f64,
    pub stop: f64,
}

/// `POST /v1/continuations`.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ContinuationRequest {
    /// The model; unset fields come from the preset.
    pub model: Option<ModelDto>,
    /// The guess for the first gait (default: chapter 4.1).
    pub initial: Option<InitialDto>,
    /// The model field continued: `suspension_stiffness`, `hip_torque.torque`, …
    /// It must belong to the model's hip-torque law.
    #[schema(value_type = ModelField)]
    pub parameter: String,
    /// From `start` to `stop` (start ≠ stop, both valid values of the parameter).
    pub range: SpanDto,
    /// Nominal step (parameter units), > 0; at most 5000 steps in the range.
    #[schema(exclusive_minimum = 0.0)]
    pub step: f64,
    /// Relative tolerance of the integrator, 1e-13–1e-6. Default 1e-10.
    #[schema(minimum = 1e-13, maximum = 1e-6)]
    pub tolerance: Option<f64>,
    /// Gaits to follow besides the one found from `initial` (at most 8): each is
    /// continued from its `value` toward both ends of the range. Newton starts
    /// from the seed without settling first, so an unstable gait — which
    /// iterating the map would leave — can be followed (e.g. chapter 5's second
    /// branch). Each `value` must lie in the range.
    #[schema(max_items = 8)]
    pub seeds: Option<Vec<ContinuationSeedDto>>,
    /// Strides per period of the gaits followed, 1–16 (default 1): the branch is
    /// of fixed points of the `period`-fold map, e.g. 2 for the period-2 gait born
    /// at a period doubling. A period-1 gait is one too, so start the range where
    /// the period-`period` gait is the one that iterating from `initial` settles on.
    #[schema(minimum = 1, maximum = 16)]
    #[serde(default, deserialize_with = "int::opt_u32")]
    pub period: Option<u32>,
}

/// A gait to continue: the parameter value and a touchdown state near the gait.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ContinuationSeedDto {
    /// The parameter value of the gait (within the continuation's range).
    pub value: f64,
    /// A touchdown state near the gait at `value`.
    pub initial: InitialDto,
}

/// A point on a branch.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct BranchPointDto {
    /// Parameter value.
    pub value: f64,
    pub fixed_point: TouchdownDto,
    pub max_modulus: Option<f64>,
    pub stable: bool,
    pub eigenvalues: Vec<EigenvalueDto>,
}

/// A branch of gaits (of the continuation's period).
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct BranchDto {
    pub points: Vec<BranchPointDto>,
    /// The index of the seed this branch was followed from; null: found from
    /// `initial` (or by scanning on from it).
    pub seed: Option<u32>,
}

/// A fold (a real multiplier through +1) or a period doubling (through −1),
/// located on the branch between the two points it lies between (regula falsi
/// on the arclength, each trial point corrected onto the branch).
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct BifurcationDto {
    /// The parameter value where the fold's tangent turns, or where
    /// `det(P_z + I)` is zero.
    pub value: f64,
    pub fixed_point: TouchdownDto,
    /// Index into `branches`.
    pub branch: usize,
}

/// A parameter value without a gait, and why (`fell:<reason>`, `no_convergence`,
/// `invalid_parameter:<field>`).
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct GapDto {
    pub value: f64,
    pub reason: String,
}

/// The result of a continuation job.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct ContinuationResult {
    pub parameter: String,
    /// Strides per period of the gaits on the branches.
    #[serde(default = "one")]
    pub period: u32,
    pub branches: Vec<BranchDto>,
    pub folds: Vec<BifurcationDto>,
    pub period_doublings: Vec<BifurcationDto>,
    pub gaps: Vec<GapDto>,
}

/// Material properties (override the species', or define a custom one).
#[derive(Clone, Debug, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MaterialDto {
    /// Young's modulus E (Pa), 1e6–1e12.
    #[schema(minimum = 1e6, maximum = 1e12)]
    pub elastic_modulus: Option<f64>,
    /// E as a range `[lo, hi]` (Pa), 1e6 ≤ lo ≤ hi ≤ 1e12; the region then works across
    /// it. Not together with `elastic_modulus`.
    #[schema(schema_with = modulus_range_schema)]
    pub elastic_modulus_range: Option<[f64; 2]>,
    /// Ultimate tensile strength σ_uts (Pa), 1e5–1e11.
    #[schema(minimum = 1e5, maximum = 1e11)]
    pub ultimate_strength: Option<f64>,
    /// Density ρ (kg/m³), 1–50000.
    #[schema(minimum = 1.0, maximum = 50000.0)]
    pub density: Option<f64>,
}

/// The wall thickness: fixed, or linear in the outer diameter (mm).
#[derive(Clone, Debug, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct WallDto {
    /// A fixed wall (mm), 0.1–500. Give it alone, or `slope` with `intercept_mm`.
    #[schema(minimum = 0.1, maximum = 500.0)]
    pub thickness_mm: Option<f64>,
    /// `t = slope · D + intercept_mm`.
    pub slope: Option<f64>,
    pub intercept_mm: Option<f64>,
}

/// Design limits.
#[derive(Clone, Debug, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ConstraintsDto {
    /// Peak shoulder force cap as a multiple of M g, 1 < r ≤ 10. Default 1.5.
    #[schema(exclusive_minimum = 1.0, maximum = 10.0)]
    pub max_force_ratio: Option<f64>,
    /// Heaviest pole (kg), 0.01–100. Default 2.
    #[schema(minimum = 0.01, maximum = 100.0)]
    pub max_pole_mass: Option<f64>,
    /// Smallest factor of safety against fracture, 0.01–100. Default 2.
    #[schema(minimum = 0.01, maximum = 100.0)]
    pub min_safety_factor: Option<f64>,
}

/// The pole the carrier has.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PoleInHandDto {
    /// Outer diameter at the shoulder (mm), 1–1000.
    #[schema(minimum = 1.0, maximum = 1000.0)]
    pub outer_diameter_mm: f64,
    /// Wall (mm), 0.1–500 and t ≤ D/2. Default: the species relation (which must
    /// give such a wall at D).
    #[schema(minimum = 0.1, maximum = 500.0)]
    pub wall_thickness_mm: Option<f64>,
    /// Length (m), 0.1–20.
    #[schema(minimum = 0.1, maximum = 20.0)]
    pub length: f64,
    /// Where the loads hang, from the shoulder (m), 0.01–10 and a ≤ L/2. Default: the
    /// ends (L/2).
    #[schema(minimum = 0.01, maximum = 10.0)]
    pub tie_distance: Option<f64>,
    /// The sag measured with the load hung on it (m), 1e-4–5: K = M g / sag, no E needed.
    #[schema(minimum = 1e-4, maximum = 5.0)]
    pub measured_sag: Option<f64>,
}

/// `POST /v1/pole-designs`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PoleDesignRequest {
    /// Load M (kg), both ends together, 0.1–200. Default 15.
    #[schema(minimum = 0.1, maximum = 200.0)]
    pub load_mass: Option<f64>,
    /// The carrier's height H (m), 0.5–2.5. Default 1.6. The sag may be at most H/2.
    #[schema(minimum = 0.5, maximum = 2.5)]
    pub carrier_height: Option<f64>,
    /// The carrier's body mass (kg), 20–200. Default 78.8.
    #[schema(minimum = 20.0, maximum = 200.0)]
    pub body_mass: Option<f64>,
    /// `kao_zhu` (default), `mao_zhu`, `pvc` or `custom` (then `material` with E,
    /// strength and density, `wall` and `diameter_range_mm` are required).
    #[schema(value_type = Option<SpeciesName>)]
    pub species: Option<String>,
    /// Material overrides.
    pub material: Option<MaterialDto>,
    /// Diameters to consider `[lo, hi]` (mm), 1 ≤ lo ≤ hi ≤ 1000. Default: the species' range.
    #[schema(schema_with = diameter_range_schema)]
    pub diameter_range_mm: Option<[f64; 2]>,
    /// Wall rule override.
    pub wall: Option<WallDto>,
    /// Limits.
    pub constraints: Option<ConstraintsDto>,
    /// Stiffness cap (N/m), 1–1e7; unset: from the model (the kram runner with
    /// these masses).
    #[schema(minimum = 1.0, maximum = 1e7)]
    pub k_max: Option<f64>,
    /// Running speed for the model (m/s), 1–6. Default 3. Walking is slower than the
    /// model's running gait and gives a lower K_max (thesis §7.7.2).
    #[schema(minimum = 1.0, maximum = 6.0)]
    pub target_speed: Option<f64>,
    /// 1 (default) or 2 poles side by side.
    #[schema(minimum = 1, maximum = 2)]
    #[serde(default, deserialize_with = "int::opt_u32")]
    pub poles: Option<u32>,
    /// The pole in hand, for a verdict.
    pub pole: Option<PoleInHandDto>,
}

/// Which constraint sets each end of a region row.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct LimitedByDto {
    /// `k_max`.
    pub length_min: String,
    /// `k_min`, `pole_mass` or `safety_factor`.
    pub length_max: String,
}

/// One diameter of the recommended region.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct RegionRowDto {
    pub outer_diameter_mm: f64,
    pub wall_thickness_mm: f64,
    /// Shortest length (m).
    pub length_min: f64,
    /// Longest length (m).
    pub length_max: f64,
    pub limited_by: LimitedByDto,
    pub feasible: bool,
    /// Angular deflection at the K_min length (degrees).
    pub angular_deflection_at_k_min_deg: f64,
}

/// The verdict on the pole in hand.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct PoleVerdictDto {
    /// Stiffness with the loads where they hang (N/m).
    pub k_eff: f64,
    /// Static sag of the ends (m).
    pub static_sag: f64,
    pub angular_deflection_deg: f64,
    /// Bending stress at the shoulder (Pa).
    pub bending_stress: f64,
    pub safety_factor: f64,
    /// Pole mass (kg), all poles.
    pub mass: f64,
    /// Where to tie the loads for a sag of about half the height (m from the shoulder); null if no place on the pole does.
    pub tie_distance: Option<f64>,
    /// The model's steady peak force of the load on the shoulder (N); null without a gait.
    pub peak_load_force: Option<f64>,
    /// The same with a rigid load (K = 500000 N/m, B = 5450 N·s/m), for comparison (N).
    pub rigid_peak_load_force: Option<f64>,
    /// `good`, `too_stiff`, `too_soft`, `may_break` or `too_heavy`.
    pub verdict: String,
}

/// A material's identity.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct SpeciesDto {
    pub id: String,
    pub name_en: String,
    pub name_zh: String,
    /// E range (Pa).
    pub elastic_modulus_range: [f64; 2],
    /// σ_uts (Pa).
    pub ultimate_strength: f64,
    /// ρ (kg/m³).
    pub density: f64,
    /// Natural outer diameters (mm).
    pub diameter_range_mm: [f64; 2],
    /// Wall thickness t(D) in mm: `slope · D + intercept_mm` (slope 0 for a fixed wall).
    pub wall_slope: f64,
    pub wall_intercept_mm: f64,
    pub sources: String,
}

/// The result of a pole design.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct PoleDesignResult {
    /// Softest stiffness (N/m): sag M g / K ≤ H/2.
    pub k_min: f64,
    /// Stiffest (N/m).
    pub k_max: f64,
    /// `model` or `given`.
    pub k_max_source: String,
    pub species: SpeciesDto,
    pub region: Vec<RegionRowDto>,
    /// Whether any diameter works.
    pub feasible: bool,
    /// Diameters that work (mm), null if none.
    pub feasible_diameter_mm: Option<[f64; 2]>,
    /// The verdict on the pole in hand, if given.
    pub pole: Option<PoleVerdictDto>,
    /// Plain-language advice.
    pub advice: Vec<String>,
    /// The region as an SVG chart (diameter in mm, length in m), like thesis Figure 7.8.
    pub region_svg: String,
}

/// Names of the model fields that can be continued or swept.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, ToSchema)]
pub enum ModelField {
    #[serde(rename = "body_mass")]
    BodyMass,
    #[serde(rename = "load_mass")]
    LoadMass,
    #[serde(rename = "leg_stiffness")]
    LegStiffness,
    #[serde(rename = "leg_damping")]
    LegDamping,
    #[serde(rename = "leg_length")]
    LegLength,
    #[serde(rename = "touchdown_angle_deg")]
    TouchdownAngleDeg,
    #[serde(rename = "suspension_stiffness")]
    SuspensionStiffness,
    #[serde(rename = "suspension_damping")]
    SuspensionDamping,
    #[serde(rename = "gravity")]
    Gravity,
    #[serde(rename = "hip_torque.torque")]
    HipTorqueTorque,
    #[serde(rename = "hip_torque.gain")]
    HipTorqueGain,
    #[serde(rename = "hip_torque.target_speed")]
    HipTorqueTargetSpeed,
}

/// What a sweep can vary: a model field, or the first touchdown's speed or angle.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, ToSchema)]
pub enum SweepParameter {
    #[serde(rename = "body_mass")]
    BodyMass,
    #[serde(rename = "load_mass")]
    LoadMass,
    #[serde(rename = "leg_stiffness")]
    LegStiffness,
    #[serde(rename = "leg_damping")]
    LegDamping,
    #[serde(rename = "leg_length")]
    LegLength,
    #[serde(rename = "touchdown_angle_deg")]
    TouchdownAngleDeg,
    #[serde(rename = "suspension_stiffness")]
    SuspensionStiffness,
    #[serde(rename = "suspension_damping")]
    SuspensionDamping,
    #[serde(rename = "gravity")]
    Gravity,
    #[serde(rename = "hip_torque.torque")]
    HipTorqueTorque,
    #[serde(rename = "hip_torque.gain")]
    HipTorqueGain,
    #[serde(rename = "hip_torque.target_speed")]
    HipTorqueTargetSpeed,
    #[serde(rename = "initial.speed")]
    InitialSpeed,
    #[serde(rename = "initial.angle_deg")]
    InitialAngleDeg,
}

/// A touchdown coordinate of a basin axis.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum BasinField {
    Speed,
    AngleDeg,
    LoadHeight,
    LoadVelocity,
}

/// A metric to plot: a summary metric, `max_modulus`, `multipliers`
/// (continuations), or a fixed-point field.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlotMetric {
    AvgSpeed,
    StrideFrequencyHz,
    StrideFrequencyRadS,
    StrideLength,
    StanceDuration,
    BodyAmplitude,
    LoadAmplitude,
    PeakLoadForce,
    MinLoadForce,
    StancePowerMean,
    StridePowerMean,
    HipTorqueMax,
    HipTorqueRms,
    MaxModulus,
    /// Continuations only: every multiplier's modulus, ordered by real part.
    Multipliers,
    Speed,
    AngleDeg,
    LoadHeight,
    LoadVelocity,
}

/// A pole material.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SpeciesName {
    KaoZhu,
    MaoZhu,
    Pvc,
    Custom,
}

fn pair_schema(lo: f64, hi: f64, nullable: bool) -> utoipa::openapi::Schema {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, SchemaType, Type};
    let item = ObjectBuilder::new()
        .schema_type(SchemaType::Type(Type::Number))
        .format(Some(utoipa::openapi::SchemaFormat::KnownFormat(
            utoipa::openapi::KnownFormat::Double,
        )))
        .minimum(Some(lo))
        .maximum(Some(hi));
    let ty = if nullable {
        SchemaType::from_iter([Type::Array, Type::Null])
    } else {
        SchemaType::Type(Type::Array)
    };
    ArrayBuilder::new()
        .schema_type(ty)
        .items(item)
        .min_items(Some(2))
        .max_items(Some(2))
        .into()
}

fn modulus_range_schema() -> utoipa::openapi::Schema {
    pair_schema(1e6, 1e12, true)
}

fn diameter_range_schema() -> utoipa::openapi::Schema {
    pair_schema(1.0, 1000.0, true)
}

fn resolution_schema() -> utoipa::openapi::Schema {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, SchemaType, Type};
    ArrayBuilder::new()
        .items(
            ObjectBuilder::new()
                .schema_type(SchemaType::Type(Type::Integer))
                .format(Some(utoipa::openapi::SchemaFormat::KnownFormat(
                    utoipa::openapi::KnownFormat::Int32,
                )))
                .minimum(Some(2))
                .maximum(Some(500)),
        )
        .min_items(Some(2))
        .max_items(Some(2))
        .into()
}

/// `{start, stop, count}`: `count` evenly spaced values including both ends.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RangeDto {
    pub start: f64,
    pub stop: f64,
    /// 1–10000.
    #[schema(minimum = 1, maximum = 10000)]
    #[serde(deserialize_with = "int::u32")]
    pub count: u32,
}

/// The second axis of a 2-D sweep.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SecondAxisDto {
    /// As `parameter`, and different from it.
    #[schema(value_type = SweepParameter)]
    pub parameter: String,
    /// The values (1–10000), or a `range`: exactly one of the two. At most 40000
    /// points in the grid.
    #[schema(min_items = 1, max_items = 10000)]
    pub values: Option<Vec<f64>>,
    pub range: Option<RangeDto>,
}

/// How sweep points are measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema, Default)]
#[serde(rename_all = "snake_case")]
pub enum SweepModeDto {
    /// After `transient_strides`, over `measure_strides` (default).
    #[default]
    Simulate,
    /// On the periodic orbit, each point seeded from its neighbour's fixed point.
    Orbit,
}

/// `POST /v1/sweeps`.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepRequest {
    pub model: Option<ModelDto>,
    pub initial: Option<InitialDto>,
    /// A model field (`suspension_stiffness`, `hip_torque.gain`, …) or `initial.speed`,
    /// `initial.angle_deg`. A model field must belong to the model's hip-torque law.
    #[schema(value_type = SweepParameter)]
    pub parameter: String,
    /// The values (1–10000), or a `range`: exactly one of the two.
    #[schema(min_items = 1, max_items = 10000)]
    pub values: Option<Vec<f64>>,
    pub range: Option<RangeDto>,
    /// A second parameter for a 2-D grid (at most 40000 points in all).
    pub second: Option<SecondAxisDto>,
    pub mode: Option<SweepModeDto>,
    /// Simulate mode: strides before measuring, 0–2000. Default 60.
    #[schema(minimum = 0, maximum = 2000)]
    #[serde(default, deserialize_with = "int::opt_u32")]
    pub transient_strides: Option<u32>,
    /// Simulate mode: strides measured, 1–200. Default 10.
    #[schema(minimum = 1, maximum = 200)]
    #[serde(default, deserialize_with = "int::opt_u32")]
    pub measure_strides: Option<u32>,
    /// Relative tolerance, 1e-13–1e-5. Default 1e-9.
    #[schema(minimum = 1e-13, maximum = 1e-5)]
    pub tolerance: Option<f64>,
}

/// How a sweep point ended.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct PointOutcomeDto {
    /// `completed`, `fell`, `no_convergence` or `invalid`.
    pub status: String,
    pub reason: Option<String>,
}

/// One point of a sweep.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepPointDto {
    /// The swept values by parameter name.
    pub values: std::collections::BTreeMap<String, f64>,
    pub outcome: PointOutcomeDto,
    pub summary: Option<SummaryDto>,
    /// Orbit mode.
    pub fixed_point: Option<TouchdownDto>,
    pub max_modulus: Option<f64>,
}

/// The result of a sweep: points in grid order (the first parameter fastest).
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepResult {
    /// The swept parameters, first then second.
    pub parameters: Vec<String>,
    /// Points along each parameter.
    pub shape: Vec<usize>,
    pub points: Vec<SweepPointDto>,
}

/// One axis of a basin grid.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BasinAxisDto {
    /// `speed` (m/s), `angle_deg` (degrees), `load_height` (m) or `load_velocity` (m/s);
    /// the load fields need a load (load_mass > 0).
    #[schema(value_type = BasinField)]
    pub field: String,
    /// start < stop.
    pub range: SpanDto,
}

/// `POST /v1/basins`.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BasinRequest {
    pub model: Option<ModelDto>,
    /// The touchdown the two other coordinates come from (default: chapter 4.1).
    pub initial: Option<InitialDto>,
    pub x: BasinAxisDto,
    pub y: BasinAxisDto,
    /// `[nx, ny]`, each 2–500, at most 40000 cells.
    #[schema(schema_with = resolution_schema)]
    #[serde(deserialize_with = "int::pair_u32")]
    pub resolution: [u32; 2],
    /// Strides per cell at most, 1–2000. Default 60.
    #[schema(minimum = 1, maximum = 2000)]
    #[serde(default, deserialize_with = "int::opt_u32")]
    pub strides: Option<u32>,
    /// Relative tolerance, 1e-12–1e-5. Default 1e-9.
    #[schema(minimum = 1e-12, maximum = 1e-5)]
    pub tolerance: Option<f64>,
}

/// The result of a basin job.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct BasinResult {
    /// Attractors found, as touchdown states: periodic gaits of period 1–16 (for
    /// period k, the first point of its orbit). A stable period-1 gait that no
    /// cell reached within `strides` (multipliers near the unit circle: the kram
    /// preset's 0.98) is found by Newton from cells still moving toward it.
    pub attractors: Vec<TouchdownDto>,
    /// Each attractor's period (strides), in the order of `attractors`.
    #[serde(default)]
    pub periods: Vec<u32>,
    /// Each attractor's whole orbit (`periods[i]` touchdown states, in stride
    /// order, starting with `attractors[i]`); a cell belongs to an attractor when
    /// its end state lies near any point of the orbit.
    #[serde(default)]
    pub orbits: Vec<Vec<TouchdownDto>>,
    /// `labels[iy][ix]`: attractor index, -1 fell, -2 undecided. A cell has the
    /// attractor's index when its end state lies within 1e-3 of the orbit, or
    /// inside the attractor's estimated capture region: the largest sublevel set
    /// of the quadratic Lyapunov function of its linearization on which sampled
    /// states all moved inward under one stride (orbits entering it converge).
    pub labels: Vec<Vec<i32>>,
    /// `arrived[iy][ix]`: whether the cell's end state came within 1e-3 of its
    /// attractor's orbit; `false` where its label comes from the capture region
    /// (the cell is on its way there), and where it fell or is undecided.
    #[serde(default)]
    pub arrived: Vec<Vec<bool>>,
    /// Grid values along x and y (in the fields' units).
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// Integer fields that also take integral JSON numbers written with a fraction
/// (`17.0`): JSON Schema counts `17.0` as an integer, serde's `u32` does not.
pub(crate) mod int {
    use serde::de::{self, Deserializer, Visitor};
    use std::fmt;

    struct U32;

    impl Visitor<'_> for U32 {
        type Value = u32;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a non-negative integer")
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<u32, E> {
            u32::try_from(v).map_err(|_| E::custom(format!("{v} is out of range")))
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<u32, E> {
            u32::try_from(v).map_err(|_| E::custom(format!("{v} is out of range")))
        }
        fn visit_f64<E: de::Error>(self, v: f64) -> Result<u32, E> {
            if v.fract() == 0.0 && (0.0..=u32::MAX as f64).contains(&v) {
                Ok(v as u32)
            } else {
                Err(E::custom(format!(
                    "expected a non-negative integer, got {v}"
                )))
            }
        }
    }

    /// `u32`.
    pub fn u32<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
        d.deserialize_any(U32)
    }

    /// `Option<u32>` (null or absent: `None`).
    pub fn opt_u32<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u32>, D::Error> {
        struct Opt;
        impl<'de> Visitor<'de> for Opt {
            type Value = Option<u32>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a non-negative integer or null")
            }
            fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
                Ok(None)
            }
            fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
                Ok(None)
            }
            fn visit_some<D2: Deserializer<'de>>(self, d: D2) -> Result<Self::Value, D2::Error> {
                super::int::u32(d).map(Some)
            }
        }
        d.deserialize_option(Opt)
    }

    /// `[u32; 2]`.
    pub fn pair_u32<'de, D: Deserializer<'de>>(d: D) -> Result<[u32; 2], D::Error> {
        #[derive(serde::Deserialize)]
        struct W(#[serde(deserialize_with = "u32")] u32);
        let [a, b]: [W; 2] = serde::Deserialize::deserialize(d)?;
        Ok([a.0, b.0])
    }
}

fn one() -> u32 {
    1
}
