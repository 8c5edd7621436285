//! The physical state of a run ([`Engine`]): the DEM alone or coupled to the gas of
//! `granbub-cfd` (cfdemCoupling model A, N DEM steps per gas step), how it advances by one
//! coupling interval, the guards after it, and the hash of its complete state.

use crate::case::Case;
use crate::error::SimError;
use granbub_cfd::coupling::CfdDem;
use granbub_cfd::CfdError;
use granbub_dem::checkpoint;
use granbub_dem::system::DemSystem;
use granbub_dem::DemError;

/// The physical state of a run: the DEM alone or coupled to the gas.
pub enum Engine {
    /// The DEM coupled to the gas.
    Coupled(Box<CfdDem>),
    /// The DEM alone (gas off) and its steps per interval.
    DemOnly(Box<DemSystem>, u64),
}

impl Engine {
    /// The DEM system (particles, container, clock).
    pub fn dem(&self) -> &DemSystem {
        match self {
            Engine::Coupled(c) => &c.dem,
            Engine::DemOnly(d, _) => d,
        }
    }

    pub(crate) fn dem_mut(&mut self) -> &mut DemSystem {
        match self {
            Engine::Coupled(c) => &mut c.dem,
            Engine::DemOnly(d, _) => d,
        }
    }

    /// Hash of the complete physical state (DEM state hash, then the gas state's bytes).
    pub fn state_hash(&self) -> u64 {
        let h = self.dem().state_hash();
        match self {
            Engine::Coupled(c) => {
                let mut b = h.to_le_bytes().to_vec();
                b.extend_from_slice(&c.gas_state_hash().to_le_bytes());
                checkpoint::fnv1a(&b)
            }
            Engine::DemOnly(..) => h,
        }
    }

    /// Restarts the wall-time profile of the step (the DEM's and the coupling's phase clocks).
    pub(crate) fn reset_profile(&mut self) {
        self.dem_mut().phase_seconds = Default::default();
        if let Engine::Coupled(c) = self {
            c.phase_seconds = Default::default();
        }
    }

    /// The step profile of a time loop of `time_loop` wall seconds and `steps` DEM steps since
    /// [`Engine::reset_profile`], with the seconds of the guards after each interval (`checks`)
    /// and of the observers, which the caller timed.
    pub(crate) fn profile(
        &self,
        time_loop: f64,
        checks: f64,
        observers: f64,
        steps: u64,
    ) -> crate::output::StepProfile {
        let d = self.dem().phase_seconds;
        let c = match self {
            Engine::Coupled(c) => c.phase_seconds,
            Engine::DemOnly(..) => Default::default(),
        };
        let mut p = crate::output::StepProfile {
            threads: self.dem().threads(),
            steps,
            time_loop,
            neighbour_build: d.neighbour_build,
            force_pass: d.force_pass,
            drift: d.drift,
            guards: d.guards + checks,
            exchange: c.exchange,
            void_fraction: c.void_fraction,
            gas_solve: c.gas_solve,
            particle_update: c.particle_update,
            observers,
            other: 0.0,
        };
        let parts: f64 = p.parts().iter().map(|x| x.1).sum();
        p.other = time_loop - parts;
        p
    }

    /// One coupling interval (N DEM steps and a gas step); returns the DEM steps done.
    pub(crate) fn advance(&mut self) -> Result<u64, SimError> {
        match self {
            Engine::Coupled(c) => {
                c.step().map_err(blow_up_cfd)?;
                Ok(c.config.dem_steps_per_gas_step)
            }
            Engine::DemOnly(d, n) => {
                d.run(*n).map_err(blow_up_dem)?;
                Ok(*n)
            }
        }
    }

    /// The guards after an interval: every particle finite and inside the box, the gas finite
    /// and its mass residual below the limit.
    pub(crate) fn check(&self, case: &Case) -> Result<(), SimError> {
        let d = self.dem();
        d.check_finite().map_err(blow_up_dem)?;
        d.check_inside().map_err(blow_up_dem)?;
        if let Engine::Coupled(c) = self {
            let t = d.time();
            if let Some(cell) = c.fields.p.iter().position(|p| !p.is_finite()) {
                let g = &c.grid;
                let ijk = [
                    cell % g.n[0],
                    (cell / g.n[0]) % g.n[1],
                    cell / (g.n[0] * g.n[1]),
                ];
                return Err(blow_up(format!(
                    "non-finite gas pressure {} in cell {ijk:?} at t = {t:.6e} s (DEM step {}, gas step {})",
                    c.fields.p[cell], d.step, c.solver.step
                )));
            }
            let m = c.last.gas.mass_error;
            if m > case.guard.max_gas_mass_error || m.is_nan() && c.last.gas.inflow > 0.0 {
                return Err(blow_up(format!(
                    "gas mass residual {m:.3e} exceeds guard.max_gas_mass_error = {:.1e} at t = {t:.6e} s (DEM step {}, gas step {}; {} pressure iterations): the gas solve diverges",
                    case.guard.max_gas_mass_error, d.step, c.solver.step, c.last.gas.cg_iterations
                )));
            }
        }
        Ok(())
    }
}

fn blow_up(what: String) -> SimError {
    SimError::BlowUp {
        what,
        checkpoint: None,
    }
}

fn blow_up_dem(e: DemError) -> SimError {
    match e {
        DemError::BlowUp { step, time, what } => {
            blow_up(format!("{what} at t = {time:.6e} s (DEM step {step})"))
        }
        e => SimError::Dem(e),
    }
}

fn blow_up_cfd(e: CfdError) -> SimError {
    match e {
        CfdError::Dem(d) => blow_up_dem(d),
        CfdError::Unstable { step, what } => blow_up(format!("gas: {what} (gas step {step})")),
        e @ CfdError::NotConverged { .. } => blow_up(format!("gas: {e} (the gas solve diverges)")),
        e => SimError::Cfd(e),
    }
}
