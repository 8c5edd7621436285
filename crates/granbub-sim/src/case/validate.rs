//! Range checks of a case: every error names the key path, the value and what is allowed.

use super::*;

impl Case {
    /// Checks every value's range; errors name the key path, the value and the allowed range.
    pub fn validate(&self) -> Result<(), CaseError> {
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(k, v, "must be > 0"))
            }
        };
        let g = &self.geometry;
        pos("geometry.width", g.width)?;
        pos("geometry.depth", g.depth)?;
        pos("geometry.fill_height", g.fill_height)?;
        pos("geometry.freeboard", g.freeboard)?;
        pos("bulk.diameter", self.bulk.diameter)?;
        pos("bulk.density", self.bulk.density)?;
        classes("bulk.size_classes", &self.bulk.size_classes)?;
        classes("cluster.size_classes", &self.cluster.size_classes)?;
        let c = &self.cluster;
        pos("cluster.width", c.width)?;
        if !(c.bottom_offset.is_finite() && c.bottom_offset >= 0.0) {
            return Err(bad(
                "cluster.bottom_offset",
                c.bottom_offset,
                "must be >= 0",
            ));
        }
        match (c.d_star, c.diameter) {
            (Some(d), None) => pos("cluster.d_star", d)?,
            (None, Some(d)) => pos("cluster.diameter", d)?,
            (Some(_), Some(_)) => {
                return Err(CaseError(
                    "cluster.d_star and cluster.diameter: give one, not both".into(),
                ))
            }
            (None, None) => {
                return Err(CaseError(
                    "cluster.d_star (or cluster.diameter): missing".into(),
                ))
            }
        }
        match (c.drho_star, c.density) {
            (Some(d), None) => pos("cluster.drho_star", d)?,
            (None, Some(d)) => {
                if !(d.is_finite() && d > self.gas.density) {
                    return Err(bad("cluster.density", d, "must be > gas.density"));
                }
            }
            (Some(_), Some(_)) => {
                return Err(CaseError(
                    "cluster.drho_star and cluster.density: give one, not both".into(),
                ))
            }
            (None, None) => {
                return Err(CaseError(
                    "cluster.drho_star (or cluster.density): missing".into(),
                ))
            }
        }
        if c.width >= g.width {
            return Err(bad("cluster.width", c.width, "must be < geometry.width"));
        }
        if c.bottom_offset + c.width >= g.fill_height {
            return Err(bad(
                "cluster.bottom_offset",
                c.bottom_offset,
                "cluster.bottom_offset + cluster.width must be < geometry.fill_height",
            ));
        }
        let m = &self.material;
        pos("material.youngs_modulus", m.youngs_modulus)?;
        if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
            return Err(bad(
                "material.poisson_ratio",
                m.poisson_ratio,
                "must be in (-1, 0.5)",
            ));
        }
        if !(m.restitution > 0.0 && m.restitution <= 1.0) {
            return Err(bad(
                "material.restitution",
                m.restitution,
                "must be in (0, 1]",
            ));
        }
        if !(m.friction.is_finite() && m.friction >= 0.0) {
            return Err(bad("material.friction", m.friction, "must be >= 0"));
        }
        let gs = &self.gas;
        if !(gs.inlet_velocity.is_finite() && gs.inlet_velocity >= 0.0) {
            return Err(bad(
                "gas.inlet_velocity",
                gs.inlet_velocity,
                "must be >= 0 m/s",
            ));
        }
        if gs.enabled && gs.inlet_velocity == 0.0 {
            // every gas quantity is relative to U: U_c* = u_c/U would divide by zero
            return Err(bad(
                "gas.inlet_velocity",
                gs.inlet_velocity,
                "must be > 0 m/s with gas.enabled = true (set gas.enabled = false for a bed without gas)",
            ));
        }
        one_of("gas.drag", &gs.drag, &DRAG_LAWS)?;
        one_of(
            "gas.void_fraction",
            &gs.void_fraction,
            &VOID_FRACTION_SCHEMES,
        )?;
        one_of("gas.inlet_frame", &gs.inlet_frame, &INLET_FRAMES)?;
        one_of(
            "contact.normal_force",
            &self.contact.normal_force,
            &NORMAL_FORCES,
        )?;
        pos("gas.density", gs.density)?;
        pos("gas.viscosity", gs.viscosity)?;
        pos("gas.gravity", gs.gravity)?;
        pos("gas.cell_size", gs.cell_size)?;
        if gs.dem_steps_per_gas_step == 0 {
            return Err(bad("gas.dem_steps_per_gas_step", 0, "must be >= 1"));
        }
        if gs.density >= self.bulk.density {
            return Err(bad("gas.density", gs.density, "must be < bulk.density"));
        }
        if gs.enabled {
            let h = gs.cell_size;
            for (k, ext) in [
                ("geometry.width", g.width),
                ("geometry.depth", g.depth),
                (
                    "geometry.fill_height + geometry.freeboard",
                    g.fill_height + g.freeboard,
                ),
            ] {
                let r = ext / h;
                if (r - r.round()).abs() > 1e-6 || r.round() < 2.0 {
                    return Err(bad(
                        k,
                        ext,
                        &format!("must be a whole number >= 2 of gas cells (gas.cell_size = {h})"),
                    ));
                }
            }
        }
        let v = &self.vibration;
        if !(v.amplitude.is_finite() && v.amplitude >= 0.0) {
            return Err(bad("vibration.amplitude", v.amplitude, "must be >= 0 m"));
        }
        if !(v.frequency.is_finite() && v.frequency >= 0.0) {
            return Err(bad("vibration.frequency", v.frequency, "must be >= 0 Hz"));
        }
        let t = &self.time;
        match (t.rayleigh_fraction, t.dt) {
            (Some(f), None) => {
                if !(f > 0.0 && f <= MAX_RAYLEIGH_FRACTION) {
                    return Err(bad(
                        "time.rayleigh_fraction",
                        f,
                        &format!("must be in (0, {MAX_RAYLEIGH_FRACTION}] (default 0.15)"),
                    ));
                }
            }
            (None, Some(dt)) => {
                pos("time.dt", dt)?;
                let tr = self.smallest_rayleigh_time();
                if dt > MAX_RAYLEIGH_FRACTION * tr {
                    return Err(bad(
                        "time.dt",
                        dt,
                        &format!(
                            "must be <= 0.3 T_R = {:.4e} s (smallest Rayleigh time {tr:.4e} s)",
                            MAX_RAYLEIGH_FRACTION * tr
                        ),
                    ));
                }
            }
            (Some(_), Some(_)) => {
                return Err(CaseError(
                    "time.rayleigh_fraction and time.dt: give one, not both".into(),
                ))
            }
            (None, None) => {
                return Err(CaseError(
                    "time.rayleigh_fraction (or time.dt): missing".into(),
                ))
            }
        }
        pos("time.end_time", t.end_time)?;
        if let Some(f) = t.settle_rayleigh_fraction {
            if !(f > 0.0 && f <= MAX_RAYLEIGH_FRACTION) {
                return Err(bad(
                    "time.settle_rayleigh_fraction",
                    f,
                    &format!(
                        "must be in (0, {MAX_RAYLEIGH_FRACTION}] (default {DEFAULT_SETTLE_RAYLEIGH_FRACTION})"
                    ),
                ));
            }
        }
        let o = &self.output;
        if !(o.vtk_interval.is_finite() && o.vtk_interval >= 0.0) {
            return Err(bad(
                "output.vtk_interval",
                o.vtk_interval,
                "must be >= 0 s (0: no VTK)",
            ));
        }
        pos("output.metrics_interval", o.metrics_interval)?;
        pos("output.strip_interval", o.strip_interval)?;
        if !(o.checkpoint_interval.is_finite() && o.checkpoint_interval >= 0.0) {
            return Err(bad(
                "output.checkpoint_interval",
                o.checkpoint_interval,
                "must be >= 0 s (0: checkpoints only on SIGINT/SIGTERM)",
            ));
        }
        if let Some(s0) = o.gas_window_start {
            if !(s0.is_finite() && s0 >= 0.0) {
                return Err(bad(
                    "output.gas_window_start",
                    s0,
                    "must be >= 0 s (remove the key for 0.05 s)",
                ));
            }
        }
        if let Some(e) = o.gas_window_end {
            let t0 = o
                .gas_window_start
                .unwrap_or(crate::output::GAS_WINDOW_START);
            if !(e.is_finite() && e > t0) {
                return Err(bad(
                    "output.gas_window_end",
                    e,
                    &format!("must be > the window's start, {t0} s (remove the key for the window of every run: two vibration periods from {t0} s)"),
                ));
            }
        }
        let gu = &self.guard;
        if !(gu.max_overlap > 0.0 && gu.max_overlap <= 1.0) {
            return Err(bad(
                "guard.max_overlap",
                gu.max_overlap,
                "must be in (0, 1] (a fraction of the radius; default 0.25)",
            ));
        }
        if !(gu.max_gas_mass_error.is_finite() && gu.max_gas_mass_error > 0.0) {
            return Err(bad(
                "guard.max_gas_mass_error",
                gu.max_gas_mass_error,
                "must be > 0 (default 1e-6)",
            ));
        }
        let skin = self.neighbour.skin;
        if !(skin.is_finite() && skin > 0.0 && skin <= self.bulk.diameter) {
            return Err(bad(
                "neighbour.skin",
                skin,
                &format!(
                    "must be in (0, bulk.diameter = {} m] (default {} m)",
                    self.bulk.diameter,
                    granbub_dem::neighbour::DEFAULT_SKIN
                ),
            ));
        }
        let s = &self.stop;
        pos("stop.surface_distance", s.surface_distance)?;
        pos("stop.bottom_distance", s.bottom_distance)?;
        if !(s.min_time.is_finite() && s.min_time >= 0.0) {
            return Err(bad("stop.min_time", s.min_time, "must be >= 0 s"));
        }
        if !(s.decided_after.is_finite() && s.decided_after >= 0.0) {
            return Err(bad("stop.decided_after", s.decided_after, "must be >= 0 s"));
        }
        if !(s.decided_hold.is_finite() && s.decided_hold >= 0.0) {
            return Err(bad(
                "stop.decided_hold",
                s.decided_hold,
                "must be >= 0 s (how long the verdict must have held)",
            ));
        }
        pos("model.re_b", self.model.re_b)?;
        pos("model.ar_b", self.model.ar_b)?;
        if !(self.model.eps > 0.0 && self.model.eps < 1.0) {
            return Err(bad("model.eps", self.model.eps, "must be in (0, 1)"));
        }
        self.model_inputs()
            .map_err(|e| CaseError(format!("model: {e}")))?;
        self.validate_size()?;
        self.validate_physics()?;
        Ok(())
    }

    /// Bounds that a run would otherwise meet only as a blow-up after the whole preparation:
    /// the vibration resolved by the time step (a period of at least 20 dt, and the box moving at
    /// most 10 % of the smaller mean particle radius per step at its peak speed A·2πf), and the
    /// gas within the Courant limit of its explicit convection (U/ε · N dt / h ≤ 1, the
    /// solver's `cfl_max`; `granbub_cfd::solver`).
    fn validate_physics(&self) -> Result<(), CaseError> {
        let dt = self.dt();
        let v = &self.vibration;
        if v.amplitude > 0.0 && v.frequency > 0.0 {
            let f_max = 1.0 / (20.0 * dt);
            if v.frequency > f_max {
                return Err(bad(
                    "vibration.frequency",
                    v.frequency,
                    &format!("a period is fewer than 20 time steps of dt = {dt:.4e} s: at most {f_max:.4e} Hz"),
                ));
            }
            let r = 0.5 * self.bulk.diameter.min(self.cluster_diameter());
            let speed = v.amplitude * 2.0 * std::f64::consts::PI * v.frequency;
            if speed * dt > 0.1 * r {
                return Err(bad(
                    "vibration.frequency",
                    v.frequency,
                    &format!(
                        "with vibration.amplitude = {} m the box moves at up to A·2πf = {speed:.4e} m/s, more than 10 % of the particle radius {r:.3e} m per time step of {dt:.4e} s: lower the frequency or the amplitude (Γ = Aω²/g = {:.4e})",
                        v.amplitude,
                        speed * 2.0 * std::f64::consts::PI * v.frequency / self.gas.gravity
                    ),
                ));
            }
        }
        let gs = &self.gas;
        if gs.enabled && gs.inlet_velocity > 0.0 {
            let dt_gas = dt * gs.dem_steps_per_gas_step as f64;
            let eps = self.model.eps;
            let courant = gs.inlet_velocity / eps * dt_gas / gs.cell_size;
            if courant.is_nan() || courant > 1.0 {
                return Err(bad(
                    "gas.inlet_velocity",
                    gs.inlet_velocity,
                    &format!(
                        "the gas in the bed (U/ε, ε = {eps}) crosses {courant:.3} cells of gas.cell_size = {} m per gas step of {dt_gas:.4e} s (gas.dem_steps_per_gas_step × dt): the Courant number must be <= 1, so U <= {:.4} m/s here (or lower gas.dem_steps_per_gas_step)",
                        gs.cell_size,
                        eps * gs.cell_size / dt_gas
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Upper bounds that keep every derived count representable (found by the mutated-input test:
    /// e.g. `cluster.drho_star = 1e308` made the cluster density infinite).
    fn validate_size(&self) -> Result<(), CaseError> {
        let c = &self.cluster;
        if let Some(d) = c.d_star {
            if d > 100.0 {
                return Err(bad("cluster.d_star", d, "must be in (0, 100]"));
            }
        }
        if let Some(d) = c.drho_star {
            if d > 100.0 {
                return Err(bad("cluster.drho_star", d, "must be in (0, 100]"));
            }
        }
        let (dc, rc) = (self.cluster_diameter(), self.cluster_density());
        if !(dc.is_finite() && dc > 0.0 && rc.is_finite() && rc > 0.0) {
            return Err(CaseError(format!(
                "cluster: diameter {dc} m and density {rc} kg/m3 must be finite and > 0"
            )));
        }
        let g = &self.geometry;
        let key_d = if c.diameter.is_some() {
            "cluster.diameter"
        } else {
            "cluster.d_star"
        };
        let key_rho = if c.density.is_some() {
            "cluster.density"
        } else {
            "cluster.drho_star"
        };
        // a cluster holds particles: at least three across its width, and they fit the depth
        if 3.0 * dc > c.width || dc > g.depth {
            let v = c.diameter.or(c.d_star).unwrap_or(dc);
            return Err(bad(
                key_d,
                v,
                &format!(
                    "gives cluster particles d_c = {dc:.4e} m, more than a third of cluster.width = {} m or more than geometry.depth = {} m: the cluster would hold (almost) no particles (at most d_c = {:.4e} m here)",
                    c.width,
                    g.depth,
                    (c.width / 3.0).min(g.depth)
                ),
            ));
        }
        let vb = self.bulk_distribution().mean_volume();
        let vc = self.cluster_distribution().mean_volume();
        let n_cluster = crate::prepare::BED_SOLID_FRACTION * c.width * c.width * g.depth
            / vc.max(f64::MIN_POSITIVE);
        if !(n_cluster.is_finite() && n_cluster <= 1e8) {
            let v = c.diameter.or(c.d_star).unwrap_or(dc);
            return Err(bad(
                key_d,
                v,
                &format!("gives {n_cluster:.3e} cluster particles (at most 1e8): raise it"),
            ));
        }
        let n =
            crate::prepare::BED_SOLID_FRACTION * g.width * g.depth * g.fill_height / vb + n_cluster;
        if !(n.is_finite() && n <= 1e8) {
            return Err(CaseError(format!(
                "geometry: the bed would hold {n:.3e} particles (at most 1e8): reduce geometry.width, geometry.depth or geometry.fill_height, or raise bulk.diameter"
            )));
        }
        let h = self.gas.cell_size;
        let cells = g.width / h * (g.fill_height + g.freeboard) / h * g.depth / h;
        if !(cells.is_finite() && cells <= 1e9) {
            return Err(bad(
                "gas.cell_size",
                h,
                "gives more than 1e9 gas cells: raise it",
            ));
        }
        let dt = self.dt();
        let tr = self.smallest_rayleigh_time();
        if let (Some(f), false) = (self.time.rayleigh_fraction, dt.is_finite() && dt > 0.0) {
            if tr.is_finite() && tr > 0.0 {
                return Err(bad(
                    "time.rayleigh_fraction",
                    f,
                    &format!("gives the time step dt = {dt:e} s (this fraction of the smallest Rayleigh time {tr:.4e} s), which is not usable: raise it (default 0.15)"),
                ));
            }
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CaseError(format!(
                "time step dt = {dt:e} s is not usable: it follows from the smallest Rayleigh time, so check material.youngs_modulus, bulk.density and bulk.diameter"
            )));
        }
        for (what, v, key, against) in [
            ("d* = d_c/d_b", self.d_star(), key_d, "bulk.diameter"),
            (
                "Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g)",
                self.drho_star(),
                key_rho,
                "bulk.density and gas.density",
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CaseError(format!(
                    "{key}: gives {what} = {v:e}, which is not usable: raise it (against {against})"
                )));
            }
        }
        let steps = self.time.end_time / dt;
        if !(steps.is_finite() && steps <= 1e12) {
            return Err(bad(
                "time.end_time",
                self.time.end_time,
                "needs more than 1e12 time steps: shorten it",
            ));
        }
        if steps < 1.0 {
            return Err(bad(
                "time.end_time",
                self.time.end_time,
                &format!("is shorter than one time step dt = {dt:.4e} s: the run would do nothing"),
            ));
        }
        Ok(())
    }
}

/// `key = "value"` must be one of `allowed`.
fn one_of(key: &str, value: &str, allowed: &[&str]) -> Result<(), CaseError> {
    if allowed.contains(&value) {
        Ok(())
    } else {
        Err(bad(
            key,
            format!("{value:?}"),
            &format!(
                "must be one of {}{}",
                allowed.join(", "),
                suggest(value, allowed)
            ),
        ))
    }
}

fn classes(key: &str, c: &[[f64; 2]]) -> Result<(), CaseError> {
    if c.is_empty() {
        return Err(bad(
            key,
            "[]",
            "needs at least one [d/d_mean, mass fraction] class",
        ));
    }
    let mut sum = 0.0;
    for (k, cl) in c.iter().enumerate() {
        if !(cl[0].is_finite() && cl[0] > 0.0) {
            return Err(bad(
                &format!("{key}[{k}][0]"),
                cl[0],
                "relative diameter must be > 0",
            ));
        }
        if !(cl[1].is_finite() && cl[1] > 0.0) {
            return Err(bad(
                &format!("{key}[{k}][1]"),
                cl[1],
                "mass fraction must be > 0",
            ));
        }
        sum += cl[1];
    }
    if (sum - 1.0).abs() > 1e-6 {
        return Err(bad(
            key,
            format!("{c:?}"),
            &format!("mass fractions sum to {sum}, must sum to 1"),
        ));
    }
    Ok(())
}
