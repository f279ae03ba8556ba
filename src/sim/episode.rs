//! Episodes: one car, one driver, until rollover, immobilisation, leaving the map, a non-finite
//! state or the time limit. The per-step log is what the dataset is built from.

use rand::RngExt;
use std::f64::consts::TAU;

use super::ball_car::BallCar;
use super::car::{Car, CarState, Command};
use super::world::SimWorld;
use crate::config::{CarModel, SimConfig, TrialConfig, VehicleConfig};
use crate::rng::Rng;
use crate::terrain::{Map, SpawnPose};

/// Why an episode ended. The names are a public interface (episodes.csv).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum EndReason {
    /// The time limit was reached.
    TimeLimit = 0,
    /// The chassis tilted past `trials.rollover_deg`.
    Rollover = 1,
    /// Forward speed stayed under `trials.stuck_speed_mps` for `trials.stuck_time_s`.
    Stuck = 2,
    /// The footprint came within `trials.edge_margin_m` of the map's edge.
    LeftMap = 3,
    /// The physics produced a non-finite state (ends the episode, never the run).
    NonFinite = 4,
    /// A planner reached its goal (navigation only).
    Goal = 5,
    /// |roll| or |pitch| passed the driver's attitude limit (navigation only).
    AttitudeLimit = 6,
}

impl EndReason {
    /// All reasons, in code order.
    pub const ALL: [EndReason; 7] = [
        EndReason::TimeLimit,
        EndReason::Rollover,
        EndReason::Stuck,
        EndReason::LeftMap,
        EndReason::NonFinite,
        EndReason::Goal,
        EndReason::AttitudeLimit,
    ];
    /// Name used in CSV files.
    pub fn name(self) -> &'static str {
        match self {
            EndReason::TimeLimit => "time_limit",
            EndReason::Rollover => "rollover",
            EndReason::Stuck => "stuck",
            EndReason::LeftMap => "left_map",
            EndReason::NonFinite => "non_finite",
            EndReason::Goal => "goal",
            EndReason::AttitudeLimit => "attitude_limit",
        }
    }
    /// Inverse of the `u8` code.
    pub fn from_code(c: u8) -> Option<EndReason> {
        EndReason::ALL.get(c as usize).copied()
    }
}

/// One physics step of the log, in the map frame (f32 to keep logs compact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLog {
    /// Simulated time after the step.
    pub t_s: f32,
    /// Chassis position.
    pub pos_m: [f32; 3],
    /// Roll, pitch, yaw.
    pub rpy_rad: [f32; 3],
    /// Body-frame velocity (forward, left, up).
    pub vel_body_mps: [f32; 3],
    /// Map-frame angular velocity.
    pub angvel_rps: [f32; 3],
    /// The command applied during the step.
    pub cmd_speed_mps: f32,
    /// Commanded steering angle.
    pub cmd_steer_rad: f32,
    /// Wheel contact bits.
    pub contacts: u8,
    /// Whether the chassis touches the ground ([`CarState::body_contact`]; not stored in
    /// trajectories).
    pub body_contact: bool,
    /// The wheels' spin speed ([`CarState::wheel_spin_mps`]; not stored in trajectories).
    pub wheel_spin_mps: f32,
}

impl StepLog {
    /// The columns of a step-log row ([`StepLog::values`]; `contacts` is stored apart).
    pub const COLUMNS: [&'static str; 15] = [
        "t_s",
        "x_m",
        "y_m",
        "z_m",
        "roll_rad",
        "pitch_rad",
        "yaw_rad",
        "v_fwd_mps",
        "v_left_mps",
        "v_up_mps",
        "wx_rps",
        "wy_rps",
        "wz_rps",
        "cmd_speed_mps",
        "cmd_steer_rad",
    ];

    /// The step as a row of [`StepLog::COLUMNS`].
    pub fn values(&self) -> [f32; 15] {
        let (p, r, v, w) = (self.pos_m, self.rpy_rad, self.vel_body_mps, self.angvel_rps);
        [
            self.t_s,
            p[0],
            p[1],
            p[2],
            r[0],
            r[1],
            r[2],
            v[0],
            v[1],
            v[2],
            w[0],
            w[1],
            w[2],
            self.cmd_speed_mps,
            self.cmd_steer_rad,
        ]
    }

    fn new(s: &CarState, cmd: Command, t_s: f64) -> StepLog {
        let f = |a: [f64; 3]| [a[0] as f32, a[1] as f32, a[2] as f32];
        StepLog {
            t_s: t_s as f32,
            pos_m: f(s.pos_m),
            rpy_rad: f(s.rpy_rad),
            vel_body_mps: f(s.vel_body_mps),
            angvel_rps: f(s.angvel_map_rps),
            cmd_speed_mps: cmd.speed_mps as f32,
            cmd_steer_rad: cmd.steer_rad as f32,
            contacts: s.contacts,
            body_contact: s.body_contact,
            wheel_spin_mps: s.wheel_spin_mps as f32,
        }
    }
}

/// A finished episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Why it ended.
    pub end: EndReason,
    /// Simulated duration.
    pub duration_s: f64,
    /// Per-step log.
    pub log: Vec<StepLog>,
    /// Time at which the final immobilisation began (for stuck episodes).
    pub stuck_since_s: Option<f64>,
}

/// Something that chooses the command for each step.
pub trait Driver {
    /// The command at simulated time `t_s` given the current state.
    fn command(&mut self, t_s: f64, state: &CarState) -> Command;
    /// Whether the driver considers its task done (a planner at its goal).
    fn done(&self, _state: &CarState) -> bool {
        false
    }
    /// Whether the state breaks a limit of the driver's task (a planner's roll / pitch limit).
    fn violated(&self, _state: &CarState) -> bool {
        false
    }
}

/// The data-collection driver of the paper: constant speed, sinusoidal steering.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SinusoidDriver {
    /// Speed command.
    pub speed_mps: f64,
    /// Steering amplitude.
    pub amplitude_rad: f64,
    /// Steering period.
    pub period_s: f64,
    /// Phase.
    pub phase_rad: f64,
}

impl SinusoidDriver {
    /// Draws amplitude, period and phase from the trial's stream.
    pub fn draw(cfg: &TrialConfig, rng: &mut Rng) -> SinusoidDriver {
        SinusoidDriver {
            speed_mps: cfg.speed_mps,
            amplitude_rad: rng
                .random_range(cfg.steer_amplitude_deg[0]..=cfg.steer_amplitude_deg[1])
                .to_radians(),
            period_s: rng.random_range(cfg.steer_period_s[0]..=cfg.steer_period_s[1]),
            phase_rad: rng.random_range(0.0..TAU),
        }
    }
}

impl Driver for SinusoidDriver {
    fn command(&mut self, t_s: f64, _state: &CarState) -> Command {
        Command {
            speed_mps: self.speed_mps,
            steer_rad: self.amplitude_rad * (TAU * t_s / self.period_s + self.phase_rad).sin(),
        }
    }
}

/// The arena's "manual" data-collection driver (the paper's 10 minutes of manual driving):
/// it heads for seeded random waypoints inside the arena (`drive_margin_m` from the bounds),
/// steering proportionally to the heading error (2 rad of steer per rad of error, clipped at
/// the steering limit), at a smooth random speed: piecewise linear between seeded knots every
/// 2 s, uniform in `drive_speed_mps`. A waypoint is replaced when reached (0.5 m) or after 15 s.
#[derive(Debug, Clone)]
pub struct WaypointDriver {
    rng: Rng,
    bounds: [f64; 4],
    speeds: [f64; 2],
    max_steer_rad: f64,
    target: [f64; 2],
    target_since_s: f64,
    knots: [(f64, f64); 2],
}

impl WaypointDriver {
    /// A driver for an arena of `size` (x, y), waypoints `margin` inside it, speeds in
    /// `speeds`; all draws come from `rng`.
    pub fn new(
        size: [f64; 2],
        margin: f64,
        speeds: [f64; 2],
        max_steer_deg: f64,
        mut rng: Rng,
    ) -> WaypointDriver {
        let bounds = [margin, size[0] - margin, margin, size[1] - margin];
        let target = [
            rng.random_range(bounds[0]..=bounds[1]),
            rng.random_range(bounds[2]..=bounds[3]),
        ];
        let v0 = rng.random_range(speeds[0]..=speeds[1]);
        let v1 = rng.random_range(speeds[0]..=speeds[1]);
        WaypointDriver {
            rng,
            bounds,
            speeds,
            max_steer_rad: max_steer_deg.to_radians(),
            target,
            target_since_s: 0.0,
            knots: [(0.0, v0), (2.0, v1)],
        }
    }
}

impl Driver for WaypointDriver {
    fn command(&mut self, t_s: f64, state: &CarState) -> Command {
        let [x, y, _] = state.pos_m;
        let (dx, dy) = (self.target[0] - x, self.target[1] - y);
        if (dx * dx + dy * dy).sqrt() < 0.5 || t_s - self.target_since_s > 15.0 {
            let b = self.bounds;
            self.target = [
                self.rng.random_range(b[0]..=b[1]),
                self.rng.random_range(b[2]..=b[3]),
            ];
            self.target_since_s = t_s;
        }
        while t_s > self.knots[1].0 {
            let v = self.rng.random_range(self.speeds[0]..=self.speeds[1]);
            self.knots = [self.knots[1], (self.knots[1].0 + 2.0, v)];
        }
        let [(t0, v0), (t1, v1)] = self.knots;
        let speed = v0 + (v1 - v0) * ((t_s - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let (dx, dy) = (self.target[0] - x, self.target[1] - y);
        let err = dy.atan2(dx) - state.rpy_rad[2];
        let err = err.sin().atan2(err.cos());
        Command {
            speed_mps: speed,
            steer_rad: (2.0 * err).clamp(-self.max_steer_rad, self.max_steer_rad),
        }
    }
}

/// An episode advanced one physics step at a time by its caller: what [`run_episode`] drives
/// with a [`Driver`], and what an environment (the Python package's `TerrainEnv`) drives with
/// its actions. The same commands give the same states to the bit either way, and a clone
/// steps on exactly as the original.
#[derive(Clone)]
pub struct Stepper {
    world: SimWorld,
    car: AnyCar,
    state: CarState,
    log: Vec<StepLog>,
    stuck_since: Option<f64>,
    max_steps: usize,
    vegetation: bool,
    half: (f64, f64),
    rollover_rad: f64,
    end: Option<EndReason>,
}

/// The car model a [`Stepper`] steps (`sim.car`).
#[derive(Clone)]
enum AnyCar {
    Multibody(Car),
    BallCast(BallCar),
}

impl AnyCar {
    fn state(&self, world: &SimWorld) -> CarState {
        match self {
            AnyCar::Multibody(c) => c.state(world),
            AnyCar::BallCast(c) => c.state(world),
        }
    }
}

impl Stepper {
    /// The car placed at `spawn` on `map`, at time 0.
    pub fn new(
        map: &Map,
        vehicle: &VehicleConfig,
        sim: &SimConfig,
        trials: &TrialConfig,
        spawn: SpawnPose,
    ) -> Stepper {
        let vegetation = map.has_vegetation();
        // The ground carries the largest tyre friction of its surfaces; the car's colliders
        // combine by `Min` and carry the friction of the surface under each wheel (`Car::spawn`,
        // `Car::apply_vegetation`).
        let ground_friction = match vehicle.vegetation_friction {
            Some(mu) if vegetation => vehicle.friction.max(mu),
            _ => vehicle.friction,
        };
        let mut world = SimWorld::new(map, sim, ground_friction);
        let (x, y, yaw, h) = (spawn.x_m, spawn.y_m, spawn.yaw_rad, |x, y| {
            map.height_at(x, y)
        });
        let car = match sim.car {
            CarModel::Multibody => AnyCar::Multibody(Car::spawn(&mut world, vehicle, x, y, yaw, h)),
            CarModel::BallCast => {
                AnyCar::BallCast(BallCar::spawn(&mut world, vehicle, x, y, yaw, h))
            }
        };
        let max_steps = (trials.time_limit_s / world.dt_s()).round() as usize;
        let state = car.state(&world);
        Stepper {
            world,
            car,
            state,
            log: Vec::with_capacity(max_steps),
            stuck_since: None,
            max_steps,
            vegetation,
            half: (
                vehicle.footprint_length_m / 2.0,
                vehicle.footprint_width_m / 2.0,
            ),
            rollover_rad: trials.rollover_deg.to_radians(),
            end: None,
        }
    }

    /// The car's state now.
    pub fn state(&self) -> &CarState {
        &self.state
    }

    /// The simulated time now (s).
    pub fn time_s(&self) -> f64 {
        self.world.time_s
    }

    /// The physics step (s): one control period.
    pub fn dt_s(&self) -> f64 {
        self.world.dt_s()
    }

    /// The log of the steps so far.
    pub fn log(&self) -> &[StepLog] {
        &self.log
    }

    /// Why the episode ended, once it has.
    pub fn end(&self) -> Option<EndReason> {
        self.end
    }

    /// Applies `cmd` for one physics step and checks the endings in [`run_episode`]'s order
    /// (`driver` answers whether its task is done or a limit broken); returns the ending, if
    /// this step ended the episode (the time limit included). A finished episode stays finished.
    pub fn step(
        &mut self,
        map: &Map,
        sim: &SimConfig,
        trials: &TrialConfig,
        cmd: Command,
        driver: &dyn Driver,
    ) -> Option<EndReason> {
        if self.end.is_some() {
            return self.end;
        }
        if self.log.len() >= self.max_steps {
            self.end = Some(EndReason::TimeLimit);
            return self.end;
        }
        let (dt, w) = (self.world.dt_s(), &mut self.world);
        match &mut self.car {
            AnyCar::Multibody(car) => {
                car.apply(w, cmd, dt);
                if self.vegetation {
                    car.apply_vegetation(w, map, &sim.vegetation);
                }
            }
            AnyCar::BallCast(car) => {
                car.apply(w, map, cmd, dt, self.vegetation);
                if self.vegetation {
                    car.apply_vegetation(w, map, &sim.vegetation);
                }
            }
        }
        self.world.step();
        self.state = self.car.state(&self.world);
        self.end = self.check(map, trials, cmd, driver);
        if self.end.is_none() && self.log.len() >= self.max_steps {
            self.end = Some(EndReason::TimeLimit);
        }
        self.end
    }

    /// The endings after a step, in order: non-finite, rollover, the driver's limit, off the
    /// map, the driver's goal, stuck.
    fn check(
        &mut self,
        map: &Map,
        trials: &TrialConfig,
        cmd: Command,
        driver: &dyn Driver,
    ) -> Option<EndReason> {
        let (state, t) = (&self.state, self.world.time_s);
        if !state.is_finite() {
            return Some(EndReason::NonFinite);
        }
        self.log.push(StepLog::new(state, cmd, t));
        if state.tilt_rad > self.rollover_rad {
            return Some(EndReason::Rollover);
        }
        if driver.violated(state) {
            return Some(EndReason::AttitudeLimit);
        }
        if footprint_off_map(state, self.half, trials.edge_margin_m, map) {
            return Some(EndReason::LeftMap);
        }
        if driver.done(state) {
            return Some(EndReason::Goal);
        }
        if state.vel_body_mps[0] < trials.stuck_speed_mps && cmd.speed_mps > trials.stuck_speed_mps
        {
            let since = *self.stuck_since.get_or_insert(t);
            if t - since >= trials.stuck_time_s {
                return Some(EndReason::Stuck);
            }
        } else {
            self.stuck_since = None;
        }
        None
    }

    /// The finished episode (an unfinished one as ended by the time limit).
    pub fn finish(self) -> Episode {
        let end = self.end.unwrap_or(EndReason::TimeLimit);
        let duration_s = self.log.last().map_or(0.0, |s| s.t_s as f64);
        Episode {
            end,
            duration_s,
            log: self.log,
            stuck_since_s: if end == EndReason::Stuck {
                self.stuck_since
            } else {
                None
            },
        }
    }
}

/// Runs one episode of `driver` from `spawn` on `map`. Never panics on bad physics: a
/// non-finite state ends the episode with [`EndReason::NonFinite`]. A stop request
/// ([`crate::interrupt`]) ends it early, as unfinished; whoever asked for the stop discards it.
pub fn run_episode(
    map: &Map,
    vehicle: &VehicleConfig,
    sim: &SimConfig,
    trials: &TrialConfig,
    spawn: SpawnPose,
    driver: &mut dyn Driver,
) -> Episode {
    let mut s = Stepper::new(map, vehicle, sim, trials, spawn);
    loop {
        if crate::interrupt::requested() {
            return s.finish();
        }
        let cmd = driver.command(s.time_s(), s.state());
        if s.step(map, sim, trials, cmd, driver).is_some() {
            return s.finish();
        }
    }
}

/// Whether a corner of the footprint (`half` = half length, half width) lies within `margin` of
/// the map's edge or beyond it.
fn footprint_off_map(state: &CarState, half: (f64, f64), margin: f64, map: &Map) -> bool {
    let (half_l, half_w) = half;
    let (cy, sy) = (state.rpy_rad[2].cos(), state.rpy_rad[2].sin());
    let m = margin;
    [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
        .iter()
        .any(|(a, b)| {
            let (f, l) = (a * half_l, b * half_w);
            let (x, y) = (
                state.pos_m[0] + f * cy - l * sy,
                state.pos_m[1] + f * sy + l * cy,
            );
            x < m || y < m || x > map.size_x_m() - m || y > map.size_y_m() - m
        })
}
