//! The plan wire types: `POST /v1/plan`'s request (the arm, start and goal,
//! the paper's parameters) and response (the tension, its optimiser report,
//! stability, sensitivity, the simulated path), and `POST /v1/potential`'s
//! grid.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::robustness;

/// Response header of `POST /v1/plot/{kind}` naming the methods missing
/// from a figure, and why (`conventional: infeasible`, or two
/// comma-separated), when a method not asked for failed.
pub const OMITTED_METHOD_HEADER: &str = "musculoplan-omitted-method";

/// A planning request: the arm, start and goal, and the paper's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "samples": 4, "arrival_time": 0.5, "v_max": 500.0, "simulate": {"duration": 3.0, "dt": 0.01}}))]
pub struct PlanRequest {
    /// Arm and muscle arrangement; omitted → the paper's arm (Table 1) and
    /// the default arrangement (docs/model.md §6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<ArmSpec>,
    /// The arm the simulation runs on, when it differs from the planning
    /// model `arm` (e.g. the rig as measured, or `arm` with attachment
    /// errors): the plan (tension, desired path, stability) is computed on
    /// `arm`, `simulation` and `metrics` come from running that tension on
    /// `plant`, and `plant_equilibrium` reports where it really settles.
    /// Same schema and defaults as `arm`; its `elbow`, if given, must equal
    /// `arm`'s. Omitted → `arm` (docs/model.md §19).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<ArmSpec>,
    /// The Monte Carlo study of `POST /v1/robustness` (read by that route
    /// only; a plan refuses it rather than ignore it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robustness: Option<robustness::RobustnessSpec>,
    /// Initial end-point position `x0` [m].
    #[schema(min_items = 2, max_items = 2)]
    pub start: [f64; 2],
    /// Desired end-point position `xf` [m].
    #[schema(min_items = 2, max_items = 2)]
    pub goal: [f64; 2],
    /// `shaped` (the paper's proposed method), `conventional` (PTP, Eq. 28)
    /// or `tracking` (a time-varying tension that follows the desired path,
    /// then the constant `terminal` tension; docs/model.md §22).
    #[serde(default)]
    pub method: Method,
    /// The desired path's time profile: the paper's `cubic` (Eq. 22) or the
    /// minimum-jerk `quintic`; used for the samples, the computed torques
    /// and `rms_path_error`, by every method.
    #[serde(default)]
    pub path: PathShape,
    /// Tracking only: the spacing of the command instants [s], in
    /// [0.001, 0.1] and at most `arrival_time / 2`; `T` is divided into
    /// whole steps, the last ending exactly at `T`. Default 0.01.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.001, maximum = 0.1)]
    pub command_dt: Option<f64>,
    /// Tracking only: the constant tension held from `T` on (default
    /// `"shaped"`, the shaped optimum of the same request; `"conventional"`,
    /// `N(θd)·50·1`; or six numbers, a `k_e` whose `N(θd) k_e` must lie in
    /// the bounds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terminal: Option<Terminal>,
    /// Arrival time `T` of the desired cubic path, Eq. (22) [s].
    #[serde(default = "default_arrival_time")]
    #[schema(default = 0.5, minimum = 0.001, maximum = 60.0)]
    pub arrival_time: f64,
    /// Number `n` of end-point samples on the desired path, Eq. (23).
    #[serde(default = "default_samples", deserialize_with = "samples")]
    #[schema(default = 4, minimum = 1, maximum = 1000)]
    pub samples: u32,
    /// Upper bound on each internal force, Eq. (20) [N]: one number or six.
    #[serde(default = "default_v_max")]
    pub v_max: Bound,
    /// Lower bound (pretension) on each internal force [N]: one number or six.
    #[serde(default = "default_v_min")]
    pub v_min: Bound,
    /// Solver for the shaped method.
    #[serde(default)]
    pub solver: Solver,
    /// Shaped method: least stiffness of the goal, `λ_min(∇²P(θd)) ≥
    /// min_stiffness` [N m/rad], so that the optimised tension keeps the goal
    /// a stable equilibrium (a convex constraint the paper does not state;
    /// see docs/paper-scenarios.md, goal E). `null` → the paper's problem
    /// exactly, which may return an unstable goal (`stability.stable`).
    #[serde(default = "default_min_stiffness")]
    #[schema(default = 0.5, minimum = 0.0, maximum = 1000.0, nullable)]
    pub min_stiffness: Option<f64>,
    /// Shaped method: a bound on the *certified* drift of the goal's rest
    /// point per mm of attachment error (`sensitivity.certified_per_mm`, an
    /// upper bound of `sensitivity.drift_per_mm`), kept by the optimiser as
    /// second-order cones (docs/model.md §21). Omitted → no bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_sensitivity: Option<SensitivityBound>,
    /// Arbitrary vector `k_e` for the conventional method; default `50·1` (Eq. 28).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 6, max_items = 6)]
    pub k_e: Option<[f64; 6]>,
    /// Forward simulation: omitted → defaults (5 s, 1 ms), `false` → none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulate: Option<Simulate>,
    /// Task-space potential grid; omitted → none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub potential: Option<GridSpec>,
}

fn default_arrival_time() -> f64 {
    0.5
}
fn default_min_stiffness() -> Option<f64> {
    Some(0.5)
}
/// `samples` as an integer, with a message that says which integers:
/// serde's own would say `expected u32` of `1e23` or `-1`.
fn samples<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<u32, D::Error> {
    struct Samples;
    impl serde::de::Visitor<'_> for Samples {
        type Value = u32;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("an integer from 1 to 1000")
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<u32, E> {
            u32::try_from(v)
                .map_err(|_| E::invalid_value(serde::de::Unexpected::Unsigned(v), &self))
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<u32, E> {
            u32::try_from(v).map_err(|_| E::invalid_value(serde::de::Unexpected::Signed(v), &self))
        }
    }
    deserializer.deserialize_u32(Samples)
}

fn default_samples() -> u32 {
    4
}
fn default_v_max() -> Bound {
    Bound::Scalar(500.0)
}
fn default_v_min() -> Bound {
    Bound::Scalar(0.0)
}

impl PlanRequest {
    /// A request with every default, from `start` to `goal`.
    pub fn new(start: [f64; 2], goal: [f64; 2]) -> Self {
        PlanRequest {
            arm: None,
            plant: None,
            robustness: None,
            start,
            goal,
            method: Method::default(),
            path: PathShape::default(),
            command_dt: None,
            terminal: None,
            arrival_time: default_arrival_time(),
            samples: default_samples(),
            v_max: default_v_max(),
            v_min: default_v_min(),
            solver: Solver::default(),
            min_stiffness: default_min_stiffness(),
            max_sensitivity: None,
            k_e: None,
            simulate: None,
            potential: None,
        }
    }
}

/// Planning method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Optimise `k_e` to match the computed torques (Eqs. 15–21).
    #[default]
    Shaped,
    /// Use `k_e` as given (PTP control, Eq. 28).
    Conventional,
    /// A tension that varies along the desired path (computed torque at
    /// every command instant), then holds a constant internal force from
    /// the arrival time on, so convergence still rests on the potential.
    Tracking,
}

/// The time profile of the desired straight-line path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PathShape {
    /// The paper's cubic, Eq. (22): zero end velocity.
    #[default]
    Cubic,
    /// The minimum-jerk quintic: zero end velocity and acceleration.
    Quintic,
}

/// The terminal tension of a tracking plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum Terminal {
    /// The tension of another method for the same request.
    Method(TerminalMethod),
    /// `N(θd) k_e` of this arbitrary vector [N].
    KE([f64; 6]),
}

/// Which method's constant tension a tracking plan ends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum TerminalMethod {
    /// The shaped optimum (with the request's bounds and stiffness floor).
    Shaped,
    /// `N(θd)·50·1` (Eq. 28).
    Conventional,
}

/// A bound on the certified rest-point drift of a shaped plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SensitivityBound {
    /// At most this certified drift [m of end point per mm of error in
    /// every attachment coordinate].
    #[schema(example = 0.05)]
    Absolute(f64),
    /// At most this multiple of the certified drift of the conventional
    /// tension `N(θd)·50·1` (Eq. 28) at the same goal; `1.2` lets the shaped
    /// plan be 20 % less robust than PTP control at worst.
    #[schema(example = 1.2)]
    Relative(f64),
}

/// Optimiser for the shaped method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// Second-order cone program (global optimum with a duality certificate).
    #[default]
    Socp,
    /// The paper's augmented Lagrangian with Nelder–Mead.
    NelderMead,
}

/// A tension bound: the same for every muscle, or one per muscle (m1..m6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum Bound {
    /// The same bound for all six muscles [N].
    Scalar(f64),
    /// One bound per muscle, m1..m6 [N].
    PerMuscle([f64; 6]),
}

impl Bound {
    /// The bound of each muscle.
    pub fn per_muscle(&self) -> [f64; 6] {
        match *self {
            Bound::Scalar(b) => [b; 6],
            Bound::PerMuscle(b) => b,
        }
    }
}

/// Arm parameters and muscle arrangement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// Link 1 and link 2 (Table 1); omitted → the paper's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 2, max_items = 2)]
    pub links: Option<[LinkSpec; 2]>,
    /// Exactly six muscles m1..m6; omitted → the default arrangement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub muscles: Option<Vec<MuscleSpec>>,
    /// Inverse-kinematics branch; omitted → `positive` (θ2 > 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elbow: Option<Elbow>,
}

/// One link (Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    /// Mass [kg].
    pub mass: f64,
    /// Length [m].
    pub length: f64,
    /// Distance of the centre of gravity from the proximal joint [m].
    pub com: f64,
    /// Moment of inertia about the centre of gravity [kg m²].
    pub inertia: f64,
    /// Joint viscosity [N m s/rad].
    pub viscosity: f64,
}

/// One straight-line muscle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MuscleSpec {
    /// Display name (`m1`..`m6`).
    pub name: String,
    /// Proximal attachment.
    pub origin: AttachmentSpec,
    /// Distal attachment.
    pub insertion: AttachmentSpec,
}

/// A point fixed on a body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AttachmentSpec {
    /// 0 = base, 1 = link 1 (frame at the shoulder), 2 = link 2 (frame at the elbow).
    #[schema(minimum = 0, maximum = 2)]
    pub body: u8,
    /// `[along, perpendicular]` in the body's frame [m].
    #[schema(min_items = 2, max_items = 2)]
    pub at: [f64; 2],
}

/// Elbow branch of the inverse kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Elbow {
    /// θ2 > 0 (the paper's workspace).
    #[default]
    Positive,
    /// θ2 < 0.
    Negative,
}

/// `simulate`: `true`/`false`, or options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum Simulate {
    /// `true` → default options; `false` → no simulation.
    Enabled(bool),
    /// Explicit options.
    Options(SimulateOptions),
}

/// Simulation options (docs/model.md §14).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulateOptions {
    /// Horizon [s], at most 60.
    #[serde(default = "default_duration")]
    #[schema(default = 5.0, minimum = 0.001, maximum = 60.0)]
    pub duration: f64,
    /// Output step [s], at least 1e-4; at most 100 001 output samples (`t = 0` and `t = duration` included).
    #[serde(default = "default_dt")]
    #[schema(default = 0.001, minimum = 0.0001)]
    pub dt: f64,
    /// Integrator.
    #[serde(default)]
    pub integrator: IntegratorKind,
}

fn default_duration() -> f64 {
    5.0
}
fn default_dt() -> f64 {
    0.001
}

impl Default for SimulateOptions {
    fn default() -> Self {
        SimulateOptions {
            duration: default_duration(),
            dt: default_dt(),
            integrator: IntegratorKind::default(),
        }
    }
}

/// ODE integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorKind {
    /// Adaptive Dormand–Prince 5(4) with dense output.
    #[default]
    Dp45,
    /// Fixed-step classical Runge–Kutta (step 0.1 ms), for comparison.
    Rk4,
}

/// A task-space grid for the potential field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// `[x_min, x_max]` [m].
    #[schema(min_items = 2, max_items = 2)]
    pub x: [f64; 2],
    /// `[y_min, y_max]` [m].
    #[schema(min_items = 2, max_items = 2)]
    pub y: [f64; 2],
    /// `[nx, ny]` points, each at least 2; `nx·ny` ≤ 1 000 000.
    #[schema(schema_with = resolution_schema)]
    pub resolution: [u32; 2],
}

/// `[nx, ny]`: two integers, each at least 2 (a grid needs both ends).
fn resolution_schema() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, KnownFormat, ObjectBuilder, SchemaFormat, Type};
    ArrayBuilder::new()
        .items(
            ObjectBuilder::new()
                .schema_type(Type::Integer)
                .format(Some(SchemaFormat::KnownFormat(KnownFormat::Int32)))
                .minimum(Some(2)),
        )
        .min_items(Some(2))
        .max_items(Some(2))
        .description(Some(
            "`[nx, ny]` points, each at least 2; `nx·ny` ≤ 1 000 000.",
        ))
        .build()
}

/// The planner's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlanResponse {
    /// The method used.
    pub method: Method,
    /// Minimum-norm arbitrary vector giving `tension` [N]: `N(θd) k_e = v`
    /// has many solutions, and this is the one equal to `v` itself. A
    /// conventional request's own `k_e` gives the same tension, so the two
    /// differ by a vector in the row space of `W(θd)`.
    pub k_e: [f64; 6],
    /// Internal force `v = N(θd) k_e` = the constant tension command (Eqs. 5, 11) [N].
    pub tension: [f64; 6],
    /// `θd` [rad].
    pub goal_joint: [f64; 2],
    /// `θ(0)` [rad].
    pub start_joint: [f64; 2],
    /// Optimiser report.
    pub optimizer: OptimizerReport,
    /// The desired path samples and their torques.
    pub desired: DesiredReport,
    /// Stability of the goal under `tension`.
    pub stability: StabilityReport,
    /// Linearised drift of the rest point per unit attachment error
    /// (docs/model.md §19).
    pub sensitivity: Sensitivity,
    /// With a `plant`: the rest point the tension settles at on the plant
    /// (Newton on `W_plant(θ) v = 0` from `θd`). Absent without a plant, or
    /// when Newton finds no rest point (docs/model.md §19).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant_equilibrium: Option<PlantEquilibrium>,
    /// Simulated motion, if requested.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulation: Option<SimulationReport>,
    /// Path metrics, with the simulation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metrics: Option<Metrics>,
    /// Tracking only: the time-varying command; `tension` is its terminal
    /// tension.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<CommandReport>,
    /// Potential grid, if requested.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub potential: Option<PotentialGrid>,
}

/// What the optimiser did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OptimizerReport {
    /// `socp`, `nelder_mead` or `none`.
    pub solver: String,
    /// Which implementation produced the answer: `dense_ipm` (the SOCP's
    /// specialised interior point, accepted only with a certified gap),
    /// `clarabel` (the SOCP's general fallback: equal bounds, infeasible
    /// boxes, anything the fast path cannot certify) or `nelder_mead`;
    /// absent for the conventional method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backend: Option<Backend>,
    /// `f(k_e)` of Eq. (17) at the answer [N m]: the value of the returned
    /// tension, after the least-tension stage.
    pub objective: f64,
    /// The Eq. (17) optimum before the least-tension stage [N m]; `objective`
    /// is the returned tension's value, at most `first_stage_objective ·
    /// (1 + 1e-3) + 1e-6`. Absent for the conventional method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_stage_objective: Option<f64>,
    /// Solver status (`optimal`, ...; `given` for the conventional method).
    pub status: String,
    /// What the least-tension stage did: `applied` (the tension returned is
    /// the least one within the cap), `not_needed` (the first stage's
    /// tension was already the least) or `skipped` (the first stage's
    /// tension is returned untested; `least_tension_skipped` says why).
    /// Absent for the conventional method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub least_tension: Option<LeastTension>,
    /// Why the least-tension stage was skipped; present only then.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub least_tension_skipped: Option<LeastTensionSkip>,
    /// Solver iterations.
    pub iterations: u32,
    /// Objective evaluations (Nelder–Mead).
    #[serde(default)]
    pub evaluations: u32,
    /// Largest violation of `v_min ≤ v ≤ v_max` [N].
    pub max_violation: f64,
    /// Certified duality gap of the first stage, i.e. of
    /// `first_stage_objective` (SOCP).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gap: Option<f64>,
    /// Wall time of the solve [s].
    pub solve_seconds: f64,
}

/// The implementation that produced an optimiser answer (the `backend` of
/// an optimiser report).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The SOCP's specialised dense interior point, accepted only with a
    /// certified duality gap.
    DenseIpm,
    /// Clarabel, the SOCP's general fallback (equal bounds, infeasible
    /// boxes, anything the fast path cannot certify).
    Clarabel,
    /// The paper's augmented Lagrangian with Nelder–Mead.
    NelderMead,
}

/// What the least-tension stage (the tension of least norm within the cap
/// `f*·(1 + 1e-3) + 1e-6` N·m of the Eq. (17) optimum `f*`) did with a
/// shaped plan's first-stage answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum LeastTension {
    /// Its answer, of smaller norm, replaced the first stage's.
    Applied,
    /// It found no tension of smaller norm: the first stage's is the least.
    NotNeeded,
    /// It gave no answer to compare (see [`LeastTensionSkip`]); the first
    /// stage's tension is returned.
    Skipped,
}

/// Why the least-tension stage was skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum LeastTensionSkip {
    /// The solver's options switch the stage off.
    Disabled,
    /// The first stage ended without an optimum (iteration, time or
    /// evaluation cap), so there is no `f*` to cap the objective at.
    FirstStageNotOptimal,
    /// The stage's solver stopped without an answer (iteration or time
    /// cap, numerical failure).
    SolverFailed,
    /// The stage's answer broke the bounds, the stiffness floor, the drift
    /// bound or the cap beyond their round-off slack.
    Rejected,
}

/// The desired path samples (Eq. 23) and torques (Eq. 26).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DesiredReport {
    /// `t_i = iT/n` [s].
    pub t: Vec<f64>,
    /// `x_i` [m].
    pub points: Vec<[f64; 2]>,
    /// `θ_d(t_i)` [rad].
    pub joint: Vec<[f64; 2]>,
    /// `τ_d(x_i)` [N m].
    pub torques: Vec<[f64; 2]>,
    /// `W(θ_i) v` [N m].
    pub achieved_torques: Vec<[f64; 2]>,
}

/// Local shape of the potential at the goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StabilityReport {
    /// `∇²P(θd)` [N m/rad].
    pub hessian: [[f64; 2]; 2],
    /// Its eigenvalues, ascending.
    pub eigenvalues: [f64; 2],
    /// Whether the goal is a strict local minimum of P.
    pub stable: bool,
}

/// How far the rest point drifts when the rig's attachment points differ
/// from the model's (docs/model.md §19): the linearisation of
/// `W(θ; p) v = 0` at the goal, `δx = J K⁻¹ S(v) δp`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Sensitivity {
    /// RMS end-point drift of the rest point for independent errors of
    /// 1 mm in each of the 24 attachment coordinates, `‖J K⁻¹ S(v)‖_F ·
    /// 1e-3` [m per mm]; `null` when the goal is not a stable equilibrium
    /// (`K` not positive definite).
    pub drift_per_mm: Option<f64>,
    /// Each muscle's share of the squared drift, m1..m6 (sums to 1);
    /// `null` with `drift_per_mm`.
    pub muscles: Option<[f64; 6]>,
    /// The certified bound `‖J‖₂ ‖diag(g) v‖ / λ_min(K(v)) · 1e-3` ≥
    /// `drift_per_mm` [m per mm] (`g_j = ‖∂w_j/∂p_j‖_F`), the quantity
    /// `max_sensitivity` bounds; `null` with `drift_per_mm`.
    pub certified_per_mm: Option<f64>,
    /// The bound the optimiser kept, `max_sensitivity` resolved to m per mm
    /// (a relative bound times the conventional tension's
    /// `certified_per_mm`); omitted without `max_sensitivity`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound_per_mm: Option<f64>,
}

/// The rest point of the planned tension on the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlantEquilibrium {
    /// Joint angles `θ*` [rad] where `W_plant(θ*) v = 0`.
    pub joint: [f64; 2],
    /// End point of `θ*` on the plant (forward kinematics) [m].
    pub point: [f64; 2],
    /// Whether `θ*` is a strict minimum of the plant's potential (both
    /// eigenvalues of `K_plant(θ*)` positive).
    pub stable: bool,
}

/// A simulated motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SimulationReport {
    /// Sample times [s].
    pub t: Vec<f64>,
    /// Joint angles [rad].
    pub theta: Vec<[f64; 2]>,
    /// End-point positions [m].
    pub x: Vec<[f64; 2]>,
}

/// Path metrics (docs/model.md §15).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Metrics {
    /// `|x(end) − xf|` [m].
    pub final_error: f64,
    /// 5% settling time [s]; `null` if it never settles within the horizon.
    pub settling_time: Option<f64>,
    /// Largest distance from the straight segment `x0 → xf` [m].
    pub max_deviation: f64,
    /// RMS distance to the desired path [m].
    pub rms_path_error: f64,
    /// Peak end-point speed [m/s].
    pub peak_speed: f64,
    /// End-point speed at the end of the run [m/s].
    pub final_speed: f64,
    /// Whether it settled, ended within 1 mm of the goal and at rest there
    /// (`final_speed` ≤ 1 mm/s). All metrics are measured on a grid of at
    /// most 2 ms, whatever the output step `dt`.
    pub converged: bool,
    /// Tracking only: the largest `‖W(θd(t_k)) α_k − τ_d(t_k)‖` over the
    /// command instants [N m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_torque_residual: Option<f64>,
    /// Tracking only: the fraction of instants with some tension at a bound
    /// and a torque residual above 1e-6 N m (the bounds cannot give the
    /// computed torque there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturated_fraction: Option<f64>,
}

/// A time-varying tension command: `tension[k]` at `t[k]`, linear in time
/// between instants, then `terminal` from the last instant (`T`) on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CommandReport {
    /// Command instants `t_k = k·command_dt`, the last exactly `T` [s].
    pub t: Vec<f64>,
    /// `α_k` at each instant, m1..m6 [N].
    pub tension: Vec<[f64; 6]>,
    /// How the command runs between instants: `linear`.
    pub hold: String,
    /// The constant tension from `T` on [N].
    pub terminal: [f64; 6],
    /// `‖W(θd(t_k)) α_k − τ_d(t_k)‖` at each instant [N m].
    pub residual: Vec<f64>,
}

/// Task-space potential grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PotentialGrid {
    /// Column coordinates [m].
    pub x: Vec<f64>,
    /// Row coordinates [m].
    pub y: Vec<f64>,
    /// `values[row][col]` = P at (x[col], y[row]) [J]; `null` if unreachable.
    pub values: Vec<Vec<Option<f64>>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_request_takes_the_paper_defaults() {
        let r: PlanRequest =
            serde_json::from_str(r#"{"start":[0.2,0.4],"goal":[-0.2,0.2]}"#).unwrap();
        assert_eq!(r, PlanRequest::new([0.2, 0.4], [-0.2, 0.2]));
        assert_eq!((r.arrival_time, r.samples), (0.5, 4));
        assert_eq!(r.v_max.per_muscle(), [500.0; 6]);
        assert_eq!(r.method, Method::Shaped);
        assert_eq!(r.solver, Solver::Socp);
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let e =
            serde_json::from_str::<PlanRequest>(r#"{"start":[0,0.3],"goal":[0,0.4],"sample":4}"#)
                .unwrap_err();
        assert!(e.to_string().contains("unknown field `sample`"), "{e}");
    }

    #[test]
    fn bounds_and_simulate_accept_both_forms() {
        let r: PlanRequest = serde_json::from_str(
            r#"{"start":[0,0.3],"goal":[0,0.4],"v_max":[1,2,3,4,5,6],"simulate":false,"solver":"nelder_mead"}"#,
        )
        .unwrap();
        assert_eq!(r.v_max, Bound::PerMuscle([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]));
        assert_eq!(r.simulate, Some(Simulate::Enabled(false)));
        assert_eq!(r.solver, Solver::NelderMead);
        let r: PlanRequest =
            serde_json::from_str(r#"{"start":[0,0.3],"goal":[0,0.4],"simulate":{"dt":0.01}}"#)
                .unwrap();
        assert_eq!(
            r.simulate,
            Some(Simulate::Options(SimulateOptions {
                dt: 0.01,
                ..SimulateOptions::default()
            }))
        );
        // Round trip.
        let back: PlanRequest = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back, r);
    }
}
