//! `pietra._pietra.Fleet`: N cars of one scenario stepped in one call, in parallel on a thread
//! pool of the fleet's own with the GIL released, for `pietra.VectorTerrainEnv`. Each car is an
//! [`EnvCar`], the single environment's, stepped on one thread: a car's states do not depend on
//! the pool's size or on the other cars.

use numpy::ndarray::{Array1, Array2, Array4};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray4, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use rayon::prelude::*;

use super::env::{EnvCar, EnvState, ObsRow, World, patch_shape};
use super::{Id, Real, guarded, value_error};

/// A batch of observations: patch `[N, C, H, W]` float32, pose `[N, 6]`, velocity `[N, 4]`,
/// goal `[N, 2]` float64.
type Batch<'py> = (
    Bound<'py, PyArray4<f32>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
);

/// A car's reward and its ending (None while its episode runs).
type Outcome = (f64, Option<&'static str>);

/// A step's result: the observations, the rewards `[N]` and the endings.
type Stepped<'py> = (
    Batch<'py>,
    Bound<'py, PyArray1<f64>>,
    Vec<Option<&'static str>>,
);

/// Every car's map, trial, ending and simulated time.
type Episodes = (Vec<usize>, Vec<usize>, Vec<Option<&'static str>>, Vec<f64>);

/// N cars on a scenario's maps, stepped together.
#[pyclass(module = "pietra._pietra")]
pub struct Fleet {
    world: World,
    cars: Vec<Option<EnvCar>>,
    pool: rayon::ThreadPool,
}

impl Fleet {
    fn index(&self, i: usize) -> PyResult<usize> {
        if i >= self.cars.len() {
            return Err(value_error(format!(
                "car {i} does not exist (the fleet has {})",
                self.cars.len()
            )));
        }
        Ok(i)
    }

    fn car(&self, i: usize) -> PyResult<&EnvCar> {
        self.cars[self.index(i)?]
            .as_ref()
            .ok_or_else(|| value_error(format!("car {i}: call reset() before step()")))
    }

    /// Steps each car that has an action in `todo` and observes every car, one car per task
    /// on the fleet's pool (inline for a single car); returns the observations and each car's
    /// (reward, ending). Every car must have an episode; a stepped car's must be running.
    fn advance<'py>(
        &mut self,
        py: Python<'py>,
        todo: &[Option<[f64; 2]>],
    ) -> PyResult<(Batch<'py>, Vec<Outcome>)> {
        let n = self.cars.len();
        for i in 0..n {
            self.car(i)?;
        }
        let layout = self.world.layout;
        let w = layout.len().max(1);
        let (mut patch, mut pose) = (vec![0.0f32; n * layout.len()], vec![0.0f64; n * 6]);
        let (mut vel, mut goal) = (vec![0.0f64; n * 4], vec![0.0f64; n * 2]);
        let sc = &self.world.sc;
        let (pool, cars) = (&self.pool, &mut self.cars);
        let one = |((car, act), (patch, (pose, (velocity, goal)))): Unit<'_>| {
            let car = car.as_mut().ok_or("call reset() before step()")?;
            let r = match act {
                Some(a) => car.step(sc, *a)?,
                None => (0.0, None),
            };
            let row = ObsRow {
                patch,
                pose,
                velocity,
                goal,
            };
            car.observe(&layout, row);
            Ok::<_, String>(r)
        };
        let results = guarded(py, || {
            let rows = |p, q, v, g| (p, (q, (v, g)));
            if n == 1 {
                let unit = (
                    (&mut cars[0], &todo[0]),
                    rows(&mut patch[..], &mut pose[..], &mut vel[..], &mut goal[..]),
                );
                return vec![one(unit)];
            }
            pool.install(|| {
                cars.par_iter_mut()
                    .zip(todo)
                    .zip(
                        patch.par_chunks_mut(w).zip(
                            pose.par_chunks_mut(6)
                                .zip(vel.par_chunks_mut(4).zip(goal.par_chunks_mut(2))),
                        ),
                    )
                    .map(one)
                    .collect()
            })
        })?;
        let results = results
            .into_iter()
            .enumerate()
            .map(|(i, r)| r.map_err(|e| value_error(format!("car {i}: {e}"))))
            .collect::<PyResult<Vec<_>>>()?;
        let (c, h, w) = patch_shape(&layout);
        let shape_err = super::shape_err;
        let batch = (
            Array4::from_shape_vec((n, c, h, w), patch)
                .map_err(shape_err)?
                .into_pyarray(py),
            Array2::from_shape_vec((n, 6), pose)
                .map_err(shape_err)?
                .into_pyarray(py),
            Array2::from_shape_vec((n, 4), vel)
                .map_err(shape_err)?
                .into_pyarray(py),
            Array2::from_shape_vec((n, 2), goal)
                .map_err(shape_err)?
                .into_pyarray(py),
        );
        Ok((batch, results))
    }
}

/// One car's share of [`Fleet::advance`]: the car, its action, and its observation rows.
type Unit<'a> = (
    (&'a mut Option<EnvCar>, &'a Option<[f64; 2]>),
    (
        &'a mut [f32],
        (&'a mut [f64], (&'a mut [f64], &'a mut [f64])),
    ),
);

#[pymethods]
impl Fleet {
    /// `n` cars (none placed yet) on the scenario file `scenario` (None: the defaults;
    /// `arena`: an arena's), stepped on `threads` workers (None: all cores).
    #[new]
    #[pyo3(signature = (n, scenario = None, arena = false, threads = None))]
    fn new(n: Id, scenario: Option<&str>, arena: bool, threads: Option<Id>) -> PyResult<Self> {
        let (Id(n), threads) = (n, threads.map(|t| t.0));
        if n == 0 {
            return Err(value_error("num_envs must be at least 1, got 0".into()));
        }
        let max = pietra::cli::MAX_THREADS;
        if threads.is_some_and(|t| t == 0 || t > max) {
            return Err(value_error(format!(
                "threads must be between 1 and {max}, got {}",
                threads.unwrap_or(0)
            )));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(Fleet {
            world: World::new(scenario, arena)?,
            cars: (0..n).map(|_| None).collect(),
            pool,
        })
    }

    /// The number of cars.
    #[getter]
    fn n(&self) -> usize {
        self.cars.len()
    }

    /// The scenario's maps (generated, then user maps).
    #[getter]
    fn n_maps(&self) -> usize {
        self.world.sc.n_maps()
    }

    /// Spawn poses per map.
    #[getter]
    fn trials_per_map(&self) -> usize {
        self.world.sc.trials.per_map
    }

    /// The commands' limits: (largest speed in m/s, largest steering angle in rad).
    #[getter]
    fn limits(&self) -> (f64, f64) {
        self.world.limits()
    }

    /// The features' shape (channels, rows along the heading, columns across it).
    #[getter]
    fn patch_shape(&self) -> (usize, usize, usize) {
        patch_shape(&self.world.layout)
    }

    /// The worker threads that step the cars.
    #[getter]
    fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Places car `i` at spawn pose `trial` of map `map_id`, with an optional `goal` (as
    /// `Simulator.reset`). A refused reset leaves car `i` without an episode.
    #[pyo3(signature = (i, map_id, trial, goal = None, goal_radius_m = Real(1.0)))]
    fn reset(
        &mut self,
        py: Python<'_>,
        i: Id,
        map_id: Id,
        trial: Id,
        goal: Option<(Real, Real)>,
        goal_radius_m: Real,
    ) -> PyResult<()> {
        let i = self.index(i.0)?;
        self.cars[i] = None;
        let goal = goal.map(|(x, y)| (x.0, y.0));
        let car = self
            .world
            .car(py, map_id.0, trial.0, goal, goal_radius_m.0)?;
        self.cars[i] = Some(car);
        Ok(())
    }

    /// Every car's observation.
    fn observations<'py>(&mut self, py: Python<'py>) -> PyResult<Batch<'py>> {
        let todo = vec![None; self.cars.len()];
        Ok(self.advance(py, &todo)?.0)
    }

    /// Steps the cars whose `mask` is true with `actions` `[N, 2]` (speed m/s, steering rad)
    /// for one physics step, in parallel; returns every car's observation, the rewards `[N]`
    /// (0 for a car not stepped) and the endings (None while an episode runs). Every stepped
    /// car must have a running episode and a finite action; nothing is stepped otherwise.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        mask: PyReadonlyArray1<'py, bool>,
    ) -> PyResult<Stepped<'py>> {
        let n = self.cars.len();
        let (a, m) = (actions.as_array(), mask.as_array());
        if a.shape() != [n, 2] || m.len() != n {
            return Err(value_error(format!(
                "actions must be [{n}, 2] and mask [{n}], have shapes {:?} and {:?}",
                a.shape(),
                m.shape()
            )));
        }
        let todo: Vec<Option<[f64; 2]>> = (0..n)
            .map(|i| m[i].then(|| [a[[i, 0]], a[[i, 1]]]))
            .collect();
        for (i, act) in todo.iter().enumerate() {
            let Some(act) = act else { continue };
            if let Some(e) = self.car(i)?.end {
                return Err(value_error(format!(
                    "car {i}: the episode ended ({e}): reset it before stepping it"
                )));
            }
            if !act.iter().all(|v| v.is_finite()) {
                return Err(value_error(format!(
                    "car {i}: the action must be finite, got {act:?}"
                )));
            }
        }
        let (batch, stepped) = self.advance(py, &todo)?;
        let (rewards, ends): (Vec<f64>, Vec<Option<&'static str>>) = stepped.into_iter().unzip();
        Ok((batch, Array1::from(rewards).into_pyarray(py), ends))
    }

    /// Car `i`'s map, trial, ending (None while it runs) and simulated time (s).
    fn episode(&self, i: Id) -> PyResult<(usize, usize, Option<&'static str>, f64)> {
        let c = self.car(i.0)?;
        Ok((c.map_id, c.trial, c.end, c.time_s()))
    }

    /// Every car's (map, trial, ending, simulated time), as lists.
    fn episodes(&self) -> PyResult<Episodes> {
        let cars: Vec<&EnvCar> = (0..self.cars.len())
            .map(|i| self.car(i))
            .collect::<PyResult<_>>()?;
        Ok((
            cars.iter().map(|c| c.map_id).collect(),
            cars.iter().map(|c| c.trial).collect(),
            cars.iter().map(|c| c.end).collect(),
            cars.iter().map(|c| c.time_s()).collect(),
        ))
    }

    /// The split of map `map_id`: "train", "val" or "test".
    fn split(&self, map_id: Id) -> PyResult<&'static str> {
        self.world.check_map(map_id.0)?;
        Ok(self.world.sc.split_of(map_id.0).name())
    }

    /// A copy of car `i`'s state (as `Simulator.get_state`; the two are interchangeable).
    fn get_state(&self, i: Id) -> PyResult<EnvState> {
        Ok(EnvState::of(self.car(i.0)?, &self.world))
    }

    /// Restores car `i` from a state of a simulator or fleet of the same scenario.
    fn set_state(&mut self, i: Id, state: &EnvState) -> PyResult<()> {
        let i = self.index(i.0)?;
        self.cars[i] = Some(state.restore(&self.world)?);
        Ok(())
    }
}
