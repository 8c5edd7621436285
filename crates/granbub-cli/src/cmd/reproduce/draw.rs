//! Drawing a reproduction: each figure and its table of paper vs granbub from the finished
//! points' summary.json, cluster.csv and gas_profile.csv.

use super::*;

/// The point's summary.json, read through the one typed [`Summary`], its verdict and
/// measurements by today's rules ([`granbub_sim::output::read_current`]; None: absent or
/// unreadable).
pub(super) fn summary(dir: &Path, p: &PointEntry) -> Option<Summary> {
    let run = Manifest::point_dir(dir, p).join(exec::RUN_DIR);
    granbub_sim::output::read_current(&run)
        .ok()
        .map(|r| r.summary)
}

pub(super) fn find(m: &Manifest, d: f64, rho: f64) -> Option<&PointEntry> {
    m.points.iter().find(|p| {
        p.d_star.is_some_and(|x| (x - d).abs() < 1e-6)
            && p.drho_star.is_some_and(|x| (x - rho).abs() < 1e-6)
    })
}

/// A summary number as written: NaN and ±inf are written as null, and read back as NaN.
pub(super) fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

pub(super) fn f3(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{v:.3}"))
}

pub(super) fn raw(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v}"))
}

pub(super) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The paper's criterion on a simulated gas shift: Δρ*_NB at the measured centre-line U_c*
/// (`ModelInputs::delta_rho_nb_at_u_c`) and the direction it gives a cluster of Δρ* `drho`
/// ("rise" below the limit, "sink" above).
pub(super) fn criterion_at(
    inputs: &ModelInputs,
    d_star: f64,
    drho: f64,
    u_c_line: Option<f64>,
) -> Option<(f64, &'static str)> {
    let nb = inputs.delta_rho_nb_at_u_c(d_star, u_c_line?).ok()?;
    Some((nb, granbub_sim::output::criterion_direction(drho, nb)))
}

/// Δρ*_NB with the 2-D finite-cluster shift of a cluster of size ratio `d` in the scale's bed
/// (`base`'s geometry), in the model's own terms: Ergun, ε and Re_b of the model inputs.
pub(super) fn nb_2d(inputs: &ModelInputs, base: &Case, d: f64) -> Option<f64> {
    use granbub_model::finite_cluster::Resistance;
    let mut m = base.finite_cluster(inputs.eps(), inputs.eps(), Resistance::Ergun);
    m.d_star = d;
    m.re_b = inputs.re_b();
    let s = m.solve().ok()?;
    let nb = m.delta_rho_nb(s.u_c_star, inputs.ar_b());
    nb.is_finite().then_some(nb)
}

/// How the cluster's centroid moved over the run, against the classifier's stagnant limit
/// ([`granbub_sim::classifier::STAGNANT`], in W_c): "rose", "sank" or "stayed".
pub(super) fn moved(dy: f64) -> &'static str {
    if dy >= granbub_sim::classifier::STAGNANT {
        "rose"
    } else if dy <= -granbub_sim::classifier::STAGNANT {
        "sank"
    } else {
        "stayed"
    }
}

/// Whether the criterion's direction is the motion: "yes", "no", or "" where the cluster stayed
/// (the criterion says nothing of how fast it moves).
pub(super) fn criterion_holds(direction: &str, motion: &str) -> &'static str {
    match (direction, motion) {
        (_, "stayed") | ("", _) | (_, "") => "",
        ("rise", "rose") | ("sink", "sank") => "yes",
        _ => "no",
    }
}

/// The direction of a regime of the map: the three rising regimes "rise", the sinking droplet
/// "sink", the stagnant cone and anything else "".
pub(super) fn direction_of(regime: &str) -> &'static str {
    match regime.parse::<Regime>().ok() {
        Some(Regime::RisingBubble | Regime::RisingFinger | Regime::DisintegratingBubble) => "rise",
        Some(Regime::SinkingDroplet) => "sink",
        _ => "",
    }
}

/// A table written as Markdown and CSV.
pub(super) struct Table {
    head: Vec<&'static str>,
    md: Vec<Vec<String>>,
    csv: Vec<Vec<String>>,
}

impl Table {
    fn new(head: Vec<&'static str>) -> Self {
        Table {
            head,
            md: Vec::new(),
            csv: Vec::new(),
        }
    }
    fn markdown(&self) -> String {
        let mut s = format!("| {} |\n", self.head.join(" | "));
        s.push_str(&format!(
            "|{}\n",
            self.head.iter().map(|_| "---|").collect::<String>()
        ));
        for r in &self.md {
            s.push_str(&format!("| {} |\n", r.join(" | ")));
        }
        s
    }
    fn csv(&self) -> String {
        let mut s = self
            .head
            .iter()
            .map(|h| csv_field(h))
            .collect::<Vec<_>>()
            .join(",")
            + "\n";
        for r in &self.csv {
            s.push_str(&r.iter().map(|c| csv_field(c)).collect::<Vec<_>>().join(","));
            s.push('\n');
        }
        s
    }
    fn write(&self, dir: &Path, title: &str, notes: &str) -> CliResult<Vec<PathBuf>> {
        let md = dir.join("table.md");
        write_text(&md, &format!("# {title}\n\n{}\n{notes}", self.markdown()))?;
        let csv = dir.join("table.csv");
        write_text(&csv, &self.csv())?;
        Ok(vec![md, csv])
    }
}

pub(super) fn state_of(dir: &Path, p: &PointEntry) -> String {
    exec::point_state(dir, p).name().to_string()
}

pub(super) fn regime_label(name: &str) -> String {
    name.parse::<Regime>()
        .map(|r| r.label().to_string())
        .unwrap_or_else(|_| name.replace('_', " "))
}

pub(super) fn scale_note(scale: Scale) -> &'static str {
    match scale {
        Scale::Paper => "Scale: paper (W = 200 mm, W_c = 30 mm, H = 250 mm, W* = 0.15).\n",
        Scale::Reduced => {
            "Scale: reduced (cases/reduced.toml: W = 120 mm, W_c = 18 mm, H = 150 mm, W* = 0.15; the paper's times).\n"
        }
        Scale::Tiny => {
            "Scale: tiny (cases/tiny.toml: W = 30 mm, W_c = 10 mm, W* = 0.33, 0.03 s per point): a check of the command, not a reproduction; its regimes mean nothing.\n"
        }
    }
}

/// Fig. 5: the time strips and the table of paper vs granbub.
pub(super) fn draw_fig5(
    dir: &Path,
    m: &Manifest,
    scale: Scale,
    compare: Option<&(PathBuf, Marker)>,
) -> CliResult<Vec<PathBuf>> {
    let figdir = dir.join("fig5");
    std::fs::create_dir_all(&figdir).map_err(|e| io_err(&figdir, e))?;
    let mut t = Table::new(vec![
        "point (d*, Δρ*)",
        "paper's regime",
        "ours",
        "confidence",
        "agrees",
        "rise speed [W_c/s]",
        "U_c* ours (centre line)",
        "U_c* model",
        "U_c* model at measured ε",
        "Δρ*_NB at our U_c*",
        "ε_c",
        "ε_b",
        "U/U_mf Ergun",
        "U/U_mf drag law",
        "u_c/U_mf,c drag law",
        "scale",
        "simulated time [s]",
        "stop reason",
        "wall time [s]",
        "why (classifier, where it differs)",
    ]);
    let mut written = Vec::new();
    let mut differ = Vec::new();
    let mut sources = vec![(dir.to_path_buf(), m.clone(), scale, true)];
    if let Some((c, mk)) = compare {
        let cm = Manifest::load(c).map_err(|e| CliError::usage(format!("--compare: {}", e.0)))?;
        let cs = Scale::from_str(&mk.scale, true).map_err(|_| {
            CliError::usage(format!(
                "--compare {}: unknown scale {:?} in {MARKER}",
                c.display(),
                mk.scale
            ))
        })?;
        sources.push((c.clone(), cm, cs, false));
    }
    // (point, source) → (regime, rise speed) of the finished runs, for the scale comparison
    let mut finished: Vec<(String, usize, String, Option<f64>)> = Vec::new();
    for fp in points(FigureName::Fig5, scale) {
        for (k, (sdir, sm, sscale, own)) in sources.iter().enumerate() {
            let (dir, m, scale, own) = (sdir.as_path(), sm, *sscale, *own);
            let Some(p) = find(m, fp.d_star, fp.drho_star) else {
                continue;
            };
            let paper = fp.paper_regime.map_or("", |r| r.name());
            let point = format!("({}, {})", fp.d_star, fp.drho_star);
            let Some(s) = summary(dir, p) else {
                let st = state_of(dir, p);
                let mut md = vec![point.clone(), regime_label(paper), st.clone()];
                md.extend((0..17).map(|_| "–".to_string()));
                md[15] = scale.name().into();
                t.md.push(md);
                let mut csv = vec![point, paper.into(), st];
                csv.extend((0..17).map(|_| String::new()));
                csv[15] = scale.name().into();
                t.csv.push(csv);
                continue;
            };
            let run = Manifest::point_dir(dir, p).join(exec::RUN_DIR);
            let strip = run.join("time_strip.png");
            if own && !strip.exists() {
                granbub_sim::render::render_dir(&run).map_err(|e| io_err(&run, e))?;
            }
            if own && strip.exists() {
                let to = figdir.join(format!("{paper}.png"));
                let bytes = std::fs::read(&strip).map_err(|e| io_err(&strip, e))?;
                if std::fs::read(&to).ok().as_deref() != Some(bytes.as_slice()) {
                    granbub_dem::io::write_atomic_bytes(&to, &bytes).map_err(|e| io_err(&to, e))?;
                }
                written.push(to);
            }
            let ours = s.regime.clone();
            let agrees = ours == paper;
            finished.push((
                point.clone(),
                k,
                ours.clone(),
                s.measured.rise_speed_w_c_per_s,
            ));
            if !agrees {
                differ.push(format!(
                    "- {point}, {} scale: the paper shows a {}, granbub finds {} — {}",
                    scale.name(),
                    regime_label(paper),
                    regime_label(&ours),
                    s.reason
                ));
            }
            let (inputs, _) = inputs_of(scale)?;
            let nb_line = criterion_at(&inputs, fp.d_star, fp.drho_star, s.measured.u_c_star_line)
                .map(|c| c.0);
            let vals = [
                s.measured.rise_speed_w_c_per_s,
                s.measured.u_c_star_line,
                s.u_c_star_model,
                s.measured.u_c_star_model_measured_eps,
                nb_line,
                s.measured.eps_cluster,
                s.measured.eps_bulk,
                finite(s.u_over_umf_ergun),
                finite(s.u_over_umf_drag),
                s.u_c_over_u_mf_c_or_from(
                    &Manifest::point_dir(dir, p).join(granbub_sweep::archive::POINT_CASE),
                ),
            ];
            let conf = s.confidence.clone();
            let stop = serde_json::to_value(s.stop_reason)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            let sim_t = finite(s.simulated_time);
            let wall = finite(s.wall_seconds);
            let reason = s.reason.clone();
            let mut md = vec![
                point.clone(),
                regime_label(paper),
                regime_label(&ours),
                conf.clone(),
                if agrees {
                    "yes".into()
                } else {
                    "**no**".into()
                },
            ];
            md.extend(vals.iter().map(|v| f3(*v)));
            // a run that a longer planned end time continues (its summary is of the shorter run)
            let sim_md = match exec::extend_to(&Manifest::point_dir(dir, p)) {
                Some(te) => format!("{} (continues to {te})", f3(sim_t)),
                None => f3(sim_t),
            };
            md.extend([
                scale.name().to_string(),
                sim_md,
                stop.clone(),
                wall.map_or("–".into(), |w| format!("{w:.0}")),
                if agrees {
                    String::new()
                } else {
                    reason.replace('|', "/")
                },
            ]);
            t.md.push(md);
            let mut csv = vec![point, paper.to_string(), ours, conf, agrees.to_string()];
            csv.extend(vals.iter().map(|v| raw(*v)));
            csv.extend([
                scale.name().to_string(),
                raw(sim_t),
                stop,
                wall.map_or(String::new(), |w| format!("{w:.1}")),
                reason,
            ]);
            t.csv.push(csv);
        }
    }
    let mut notes = String::from(scale_note(scale));
    notes.push_str(
        "U_c* ours: U* on the cluster's cells of the gas-cell row through the cluster centre, averaged over whole vibration periods (the paper's Fig. 2d/3a definition); model: Eqs. 3.1-3.3 at ε = 0.4, and at the measured ε_b, ε_c. Δρ*_NB at our U_c*: the model's neutral buoyancy limit (App. B, ε = 0.4) with the measured U_c* in place of the model's; by the paper's criterion a cluster rises below it. u_c/U_mf,c drag law: U U_c* (ours) over the homogeneous minimum fluidization velocity of the cluster's particles under the run's drag law at the measured ε_c, the same criterion in the simulation's own terms (rise above 1). Rise speed: least-squares centroid speed over the run.\n",
    );
    if let Some((cdir, cs)) = sources.get(1).map(|x| (x.0.clone(), x.2)) {
        if cs != scale {
            notes.push_str(scale_note(cs));
        }
        notes.push_str(&format!(
            "\nRows in pairs: this folder ({} scale) first, then {} ({} scale). Finished in both:\n",
            scale.name(),
            granbub_sweep::collect::folder_label(&cdir),
            cs.name()
        ));
        for (pt, _, reg, rise) in finished.iter().filter(|f| f.1 == 0) {
            let Some((_, _, reg2, rise2)) = finished.iter().find(|f| f.0 == *pt && f.1 == 1) else {
                continue;
            };
            notes.push_str(&format!(
                "- {pt}: regime {} / {} ({}), rise speed {} / {} W_c/s\n",
                regime_label(reg),
                regime_label(reg2),
                if reg == reg2 { "same" } else { "**differs**" },
                f3(*rise),
                f3(*rise2)
            ));
        }
    }
    if differ.is_empty() {
        notes.push_str("\nEvery finished point comes out as the paper's regime.\n");
    } else {
        notes.push_str("\nWhere granbub differs from the paper:\n");
        for d in &differ {
            notes.push_str(d);
            notes.push('\n');
        }
    }
    written.extend(t.write(
        dir,
        "Fig. 5: the paper's five examples, paper vs granbub",
        &notes,
    )?);
    Ok(written)
}

pub(super) fn inputs_of(scale: Scale) -> CliResult<(ModelInputs, f64)> {
    let c = scale.case();
    let i = c.model_inputs().map_err(CliError::from)?;
    Ok((i, c.w_star()))
}

/// Fig. 3a: simulated U_c* on the model's curves.
pub(super) fn draw_fig3a(dir: &Path, m: &Manifest, scale: Scale) -> CliResult<Vec<PathBuf>> {
    let (inputs, w) = inputs_of(scale)?;
    let mut t = Table::new(vec![
        "d*",
        "Δρ*",
        "U_c* model (this W*)",
        "U_c* model (W* → 0)",
        "U_c* granbub (centre line)",
        "U_c* granbub (cluster cells)",
        "U_c* model at measured ε",
        "U_c* 2-D Ergun (measured ε)",
        "U_c* 2-D Koch-Hill (measured ε)",
        "U_c* 2-D on the run's gas grid (its law)",
        "granbub / 2-D (its law)",
        "granbub / 2-D on its grid",
        "ε_c",
        "ε_b",
        "window periods",
        "status",
    ]);
    let mut pts = Vec::new();
    for p in points(FigureName::Fig3a, scale) {
        let d = p.d_star;
        let Some(p) = find(m, d, 1.0) else { continue };
        let model = inputs.gas_shift(d, w).ok().map(|g| g.u_c_star);
        let model0 = inputs.gas_shift(d, 0.0).ok().map(|g| g.u_c_star);
        let s = summary(dir, p);
        let line = s.as_ref().and_then(|s| s.measured.u_c_star_line);
        let vol = s.as_ref().and_then(|s| s.u_c_star_sim);
        if let Some(v) = line {
            pts.push(granbub_plot::Fig3Point {
                d_star: d,
                value: v,
                measure: granbub_plot::Fig3Measure::CentreLine,
            });
        }
        if let Some(v) = vol {
            pts.push(granbub_plot::Fig3Point {
                d_star: d,
                value: v,
                measure: granbub_plot::Fig3Measure::VolumeMean,
            });
        }
        let eps_c = s.as_ref().and_then(|s| s.measured.eps_cluster);
        let eps_b = s.as_ref().and_then(|s| s.measured.eps_bulk);
        let two_d = finite_cluster_at(dir, p, scale, eps_b, eps_c);
        let ratio = line.zip(two_d.own_law).map(|(a, b)| a / b);
        let ratio_grid = line.zip(two_d.run_grid).map(|(a, b)| a / b);
        let vals = [
            model,
            model0,
            line,
            vol,
            s.as_ref()
                .and_then(|s| s.measured.u_c_star_model_measured_eps),
            two_d.ergun,
            two_d.koch_hill,
            two_d.run_grid,
            ratio,
            ratio_grid,
            eps_c,
            eps_b,
        ];
        let periods = s
            .as_ref()
            .and_then(|s| finite(s.measured.gas_window_periods));
        let st = state_of(dir, p);
        let mut md = vec![d.to_string(), "1".to_string()];
        md.extend(vals.iter().map(|v| f3(*v)));
        md.push(periods.map_or("–".into(), |v| format!("{v:.0}")));
        md.push(st.clone());
        t.md.push(md);
        let mut csv = vec![d.to_string(), "1".to_string()];
        csv.extend(vals.iter().map(|v| raw(*v)));
        csv.push(raw(periods));
        csv.push(st);
        t.csv.push(csv);
    }
    let fig = dir.join("fig3a.png");
    // W* to 4 decimals in the legend (1/3 as 0.3333)
    let w4 = (w * 1e4).round() / 1e4;
    let extra = finite_cluster_curves(scale)?;
    granbub_plot::gas_shift_figure_with(&fig, &inputs, &[0.0, w4], &pts, &extra)
        .map_err(CliError::from)?;
    let mut written = vec![fig];
    let notes = format!(
        "{}Model: the gas shift of Eqs. 3.1-3.3 at W* = {w:.3} and W* → 0 (ε = 0.4). Centre line: the paper's definition (U* on the cluster's cells of the gas-cell row through the cluster centre, whole vibration periods); cluster cells: the mean over all the cluster's gas cells.\n2-D: the finite-cluster model (granbub_model::finite_cluster: the bed's steady gas flow face on, round the square cluster at the case's geometry and Re_b = U d_b/ν) at the run's measured ε_b, ε_c, with Ergun's and Koch-Hill's resistance, converged (16 cells across the cluster, within 0.2 % of the grid limit); on the run's gas grid: the same with the run's drag law on the run's gas cells over the bed, the cluster as each cell's share as the run measured it (the cluster's share of the solid per column on the centre row, gas_profile.csv, over the cluster's rows), measured as the run measures its centre line. granbub / 2-D: the centre line over the converged 2-D model with the run's law, and over the 2-D model on the run's grid.\n",
        scale_note(scale)
    );
    written.extend(t.write(
        dir,
        "Fig. 3a: gas shift U_c*, paper's model vs granbub",
        &notes,
    )?);
    Ok(written)
}

/// The 2-D finite-cluster model at a fig3a point's measured void fractions.
#[derive(Debug, Default)]
pub(super) struct TwoD {
    /// Converged, Ergun's resistance.
    pub ergun: Option<f64>,
    /// Converged, Koch-Hill's resistance.
    pub koch_hill: Option<f64>,
    /// Converged, the run's drag law (None where the model does not have it).
    pub own_law: Option<f64>,
    /// On the run's gas grid with the run's drag law.
    pub run_grid: Option<f64>,
}

/// The point's case: its planned case.toml, or the scale's case at the point's d*.
fn point_case(dir: &Path, p: &PointEntry, scale: Scale) -> Case {
    Case::read_file(&Manifest::point_dir(dir, p).join("case.toml")).unwrap_or_else(|| {
        let mut c = scale.case();
        c.cluster.d_star = p.d_star;
        c.cluster.diameter = None;
        c
    })
}

pub(super) fn finite_cluster_at(
    dir: &Path,
    p: &PointEntry,
    scale: Scale,
    eps_b: Option<f64>,
    eps_c: Option<f64>,
) -> TwoD {
    use granbub_model::finite_cluster::Resistance;
    let (Some(eb), Some(ec)) = (eps_b, eps_c) else {
        return TwoD::default();
    };
    let case = point_case(dir, p, scale);
    let solve = |law| {
        case.finite_cluster(eb, ec, law)
            .solve()
            .ok()
            .map(|s| s.u_c_star)
    };
    let own = case.finite_cluster_resistance();
    let (nx, ny) = case.gas_cells_over_bed();
    let share = profile(dir, p).and_then(|rows| measured_share(&case, nx, ny, &rows));
    TwoD {
        ergun: solve(Resistance::Ergun),
        koch_hill: solve(Resistance::KochHill),
        own_law: own.and_then(solve),
        run_grid: own.and_then(|law| {
            case.finite_cluster(eb, ec, law)
                .solve_on_cells(nx, ny, share.as_deref())
                .ok()
                .map(|s| s.u_c_star)
        }),
    }
}

/// The cluster's share of each gas cell over the bed as the run measured it: the cluster's share
/// of the solid per column on the centre row (gas_profile.csv), times each row's overlap with
/// the cluster's initial height (the cluster has not moved in a gas-shift run: its centroid
/// moves less than 0.5 mm in 0.25 s). None when the profile does not match the grid.
fn measured_share(case: &Case, nx: usize, ny: usize, rows: &[[f64; 3]]) -> Option<Vec<f64>> {
    if rows.len() != nx {
        return None;
    }
    let h = case.geometry.fill_height / ny as f64;
    let y0 = case.cluster.bottom_offset;
    let y1 = y0 + case.cluster.width;
    let mut share = vec![0.0; nx * ny];
    for j in 0..ny {
        let (a, b) = (j as f64 * h, (j + 1) as f64 * h);
        let overlap = (b.min(y1) - a.max(y0)).max(0.0) / h;
        for (i, r) in rows.iter().enumerate() {
            share[j * nx + i] = overlap * r[2].clamp(0.0, 1.0);
        }
    }
    Some(share)
}

/// The 2-D model's curves U_c*(d*) at the scale's geometry and ε = the case's model ε, with
/// Ergun's and Koch-Hill's resistance, for Fig. 3a.
fn finite_cluster_curves(scale: Scale) -> CliResult<Vec<granbub_plot::ExtraCurve>> {
    use granbub_model::finite_cluster::Resistance;
    let base = scale.case();
    let eps = base.model.eps;
    let ds = super::super::plot::finite_d_stars();
    let mut out = Vec::new();
    for law in [Resistance::Ergun, Resistance::KochHill] {
        let pts: Result<Vec<(f64, f64)>, _> = ds
            .iter()
            .map(|&d| {
                let mut m = base.finite_cluster(eps, eps, law);
                m.d_star = d;
                m.solve().map(|s| (d, s.u_c_star))
            })
            .collect();
        out.push(granbub_plot::ExtraCurve {
            label: format!("2-D finite cluster ({}, ε = {eps})", law.name()),
            points: pts.map_err(super::super::finite::fc_error)?,
            like_series: None,
        });
    }
    Ok(out)
}

/// (x, u*, cluster share) rows of a run's gas_profile.csv.
pub(super) fn profile(dir: &Path, p: &PointEntry) -> Option<Vec<[f64; 3]>> {
    let path = Manifest::point_dir(dir, p)
        .join(exec::RUN_DIR)
        .join(granbub_sim::output::PROFILE_CSV);
    granbub_sim::output::read_table::<3>(&path)
}

/// Fig. 2d: two U* profiles with the model's levels.
pub(super) fn draw_fig2d(dir: &Path, m: &Manifest, scale: Scale) -> CliResult<Vec<PathBuf>> {
    let (inputs, w) = inputs_of(scale)?;
    let width = scale.case().geometry.width;
    let mut t = Table::new(vec![
        "d*",
        "U_c* model",
        "U_b* model",
        "U_c* granbub (centre line)",
        "U* granbub beside the cluster",
        "status",
    ]);
    let mut profiles = Vec::new();
    for &d in &FIG2D_D {
        let Some(p) = find(m, d, 1.0) else { continue };
        let gs = inputs.gas_shift(d, w).ok();
        let (uc, ub) = (gs.map(|g| g.u_c_star), gs.map(|g| g.u_b_star));
        let s = summary(dir, p);
        let rows = if s.is_some() { profile(dir, p) } else { None };
        let line = s.and_then(|s| s.measured.u_c_star_line);
        let beside = rows.as_ref().and_then(|r| {
            let v: Vec<f64> = r.iter().filter(|q| q[2] == 0.0).map(|q| q[1]).collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        });
        if let Some(r) = &rows {
            profiles.push(granbub_plot::Profile {
                label: format!("d* = {d}"),
                points: r.iter().map(|q| (q[0] / width, q[1])).collect(),
                u_c_model: uc,
                u_b_model: ub,
            });
        }
        let st = state_of(dir, p);
        let vals = [uc, ub, line, beside];
        let mut md = vec![d.to_string()];
        md.extend(vals.iter().map(|v| f3(*v)));
        md.push(st.clone());
        t.md.push(md);
        let mut csv = vec![d.to_string()];
        csv.extend(vals.iter().map(|v| raw(*v)));
        csv.push(st);
        t.csv.push(csv);
    }
    let fig = dir.join("fig2d.png");
    granbub_plot::profiles_figure(
        &fig,
        &profiles,
        w,
        &format!("U* through the cluster centre, W* = {w:.2} (Fig. 2d)"),
    )
    .map_err(CliError::from)?;
    let mut written = vec![fig];
    let notes = format!(
        "{}Simulation: gas_profile.csv (U* = |ε u|/U along the gas-cell row through the cluster centre, whole vibration periods); model: U_c*, U_b* of Eqs. 3.1-3.3 (ε = 0.4).\n",
        scale_note(scale)
    );
    // on a shared fig3a folder the fig3a table stays; fig2d's goes beside it
    if dir.join("fig3a.png").exists() || marker(dir)?.is_some_and(|m| m.figure == "fig3a") {
        let md = dir.join("table_fig2d.md");
        write_text(
            &md,
            &format!(
                "# Fig. 2d: U* profiles, paper's model vs granbub\n\n{}\n{notes}",
                t.markdown()
            ),
        )?;
        let csv = dir.join("table_fig2d.csv");
        write_text(&csv, &t.csv())?;
        written.extend([md, csv]);
    } else {
        written.extend(t.write(
            dir,
            "Fig. 2d: U* profiles, paper's model vs granbub",
            &notes,
        )?);
    }
    Ok(written)
}

/// Fig. 4: the sweep's regime map and agreement table (granbub_sweep::collect).
pub(super) fn draw_fig4(
    dir: &Path,
    m: &Manifest,
    scale: Scale,
    with_fig5: Option<&Path>,
) -> CliResult<Vec<PathBuf>> {
    let others: Vec<PathBuf> = with_fig5.map(Path::to_path_buf).into_iter().collect();
    let c = collect::collect_with(dir, &others).map_err(sweep::fail)?;
    let own = m.points.len();
    let (inputs, w) = inputs_of(scale)?;
    let map = RegimeMap::new(inputs, w, None).map_err(CliError::from)?;
    let mut t = Table::new(vec![
        "point (d*, Δρ*)",
        "where",
        "Δρ*_NB",
        "model regime",
        "ours",
        "confidence",
        "agrees",
        "Δρ*_NB at our U_c*",
        "criterion at our U_c*",
        "Δρ*_NB 2-D",
        "criterion 2-D",
        "moved (Δȳ [W_c])",
        "criterion holds",
        "criterion 2-D holds",
        "u_c/U_mf,c (drag law, ε_c)",
        "status",
    ]);
    let pts = points(FigureName::Fig4, scale);
    // finished points that moved, and of them those the criterion at our U_c* got right
    let (mut moved_n, mut held_n, mut map_held_n, mut held_2d_n) = (0, 0, 0, 0);
    let base = scale.case();
    for r in &c.rows {
        let (Some(d), Some(rho)) = (r.d_star, r.drho_star) else {
            continue;
        };
        // the planned values (the case's Δρ* is recomputed from the density: 0.7999...); rows
        // past the folder's own are --with-fig5's examples
        let from_fig5 = r.index >= own;
        if from_fig5 && r.status != "done" {
            continue;
        }
        let planned = if from_fig5 { &FIG5[..] } else { &pts[..] }
            .iter()
            .find(|p| (p.d_star - d).abs() < 1e-6 && (p.drho_star - rho).abs() < 1e-6);
        let what = match planned {
            Some(p) if from_fig5 => format!(
                "Fig. 5 example (paper: {})",
                p.paper_regime.map_or("–", |g| g.label())
            ),
            Some(p) => p.what.to_string(),
            None => String::new(),
        };
        // where the paper finds cones: a map point in the cone band, or Fig. 5's cone example
        let paper_cone = planned.is_some_and(|p| {
            p.what.contains("cone band") || p.paper_regime == Some(Regime::StagnantCone)
        });
        let (d, rho) = planned.map_or((d, rho), |p| (p.d_star, p.drho_star));
        let nb = map.column(d).ok().map(|c| c.nb);
        let model = r.analytic_regime.clone().unwrap_or_default();
        let ours = r.regime.clone().unwrap_or_default();
        let agrees = if r.status != "done" {
            String::new()
        } else if ours == model {
            "yes".into()
        } else if ours == "stagnant_cone" && paper_cone {
            "cone (no model line)".into()
        } else {
            "no".into()
        };
        let point = format!("({d}, {rho})");
        let done = r.status == "done";
        let crit = criterion_at(&inputs, d, rho, r.u_c_star_line).filter(|_| done);
        let dy = r.centroid_rise.filter(|_| done);
        let fluidization = r.u_c_over_u_mf_c.filter(|_| done);
        let motion = dy.map_or("", moved);
        let holds = criterion_holds(crit.map_or("", |c| c.1), motion);
        let nb2 = nb_2d(&inputs, &base, d);
        let dir2 = nb2.map_or("", |nb| granbub_sim::output::criterion_direction(rho, nb));
        let holds2 = criterion_holds(dir2, motion);
        if !holds.is_empty() {
            moved_n += 1;
            held_n += usize::from(holds == "yes");
            map_held_n += usize::from(criterion_holds(direction_of(&model), motion) == "yes");
            held_2d_n += usize::from(holds2 == "yes");
        }
        let motion_md = dy.map_or("–".into(), |y| format!("{motion} ({y:+.2})"));
        t.md.push(vec![
            point.clone(),
            what.clone(),
            f3(nb),
            regime_label(&model),
            if ours.is_empty() {
                "–".into()
            } else {
                regime_label(&ours)
            },
            r.confidence.clone().unwrap_or_else(|| "–".into()),
            if agrees == "no" {
                "**no**".into()
            } else {
                agrees.clone()
            },
            f3(crit.map(|c| c.0)),
            crit.map_or("–", |c| c.1).into(),
            f3(nb2),
            if dir2.is_empty() { "–" } else { dir2 }.into(),
            motion_md,
            if holds == "no" {
                "**no**".into()
            } else {
                holds.into()
            },
            if holds2 == "no" {
                "**no**".into()
            } else {
                holds2.into()
            },
            f3(fluidization),
            r.status.clone(),
        ]);
        t.csv.push(vec![
            point,
            what,
            raw(nb),
            model,
            ours,
            r.confidence.clone().unwrap_or_default(),
            agrees,
            raw(crit.map(|c| c.0)),
            crit.map_or("", |c| c.1).into(),
            raw(nb2),
            dir2.into(),
            raw(dy),
            holds.into(),
            holds2.into(),
            raw(fluidization),
            r.status.clone(),
        ]);
    }
    let mut written = Vec::new();
    let fig = dir.join("fig4.png");
    if let Some(src) = c.maps.first() {
        let bytes = std::fs::read(src).map_err(|e| io_err(src, e))?;
        granbub_dem::io::write_atomic_bytes(&fig, &bytes).map_err(|e| io_err(&fig, e))?;
        written.push(fig);
    }
    let mut notes = format!(
        "{}Model regime: the analytic map of section 5 (no cone band: the paper gives none); its Δρ*_NB at W* = {w:.3}.\n\nAgreement (rows: model, columns: granbub, finished runs):\n\n```\n{}```\n",
        scale_note(scale),
        collect::agreement_table(&c.agreement)
    );
    notes.push_str(&format!(
        "\nThe paper's criterion on our own gas shift (Δρ*_NB at our U_c*: the model's limit, App. B at ε = 0.4, with the measured centre-line U_c* in place of the model's; a cluster rises below it): of the {moved_n} finished points whose centroid moved by at least {} W_c, it gives the direction of {held_n}; the model's map (its rising regimes against the sinking droplet) gives the direction of {map_held_n}; the criterion with the 2-D finite-cluster shift (Δρ*_NB 2-D: granbub_model::finite_cluster at the scale's geometry, Ergun, ε = 0.4, the model's Re_b) gives the direction of {held_2d_n}.\n",
        granbub_sim::classifier::STAGNANT
    ));
    notes.push_str("u_c/U_mf,c (drag law, ε_c): the same criterion in the simulation's own terms, the gas speed U U_c* through the cluster over the homogeneous minimum fluidization velocity of its particles under the run's drag law at the measured ε_c (rise above 1).\n");
    if c.cone_band.is_empty() {
        notes.push_str("\nNo point came out as a stagnant cone: no cone band estimated.\n");
    } else {
        notes.push_str("\nStagnant cone band from the simulations (largest Δρ* classified stagnant cone per d*):\n");
        for (d, up) in &c.cone_band {
            notes.push_str(&format!("- d* = {d}: Δρ*_upper ≥ {up}\n"));
        }
    }
    if let Some(f5) = with_fig5 {
        notes.push_str(&format!(
            "\nRows \"Fig. 5 example\": the points of the fig5 folder {} (same case; their own end times), counted in the map, the agreement and the cone band.\n",
            granbub_sweep::collect::folder_label(f5)
        ));
    }
    written.extend(t.write(
        dir,
        &format!(
            "Fig. 4: regime map at W* = {w:.2}, model vs granbub ({} points)",
            t.md.len()
        ),
        &notes,
    )?);
    written.push(c.results_csv);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_criterion_at_a_measured_gas_shift_and_the_motion() {
        let inputs = ModelInputs::paper();
        // the model's own U_c* gives the model's limit: below it the cluster should rise
        let uc = inputs.gas_shift(1.5, 0.15).unwrap().u_c_star;
        let nb = inputs.delta_rho_nb(1.5, 0.15).unwrap();
        assert_eq!(
            criterion_at(&inputs, 1.5, 0.8, Some(uc)),
            Some((nb, "rise"))
        );
        assert_eq!(criterion_at(&inputs, 1.5, 1.0, Some(uc)).unwrap().1, "sink");
        // (1.5, 0.8) at its measured U_c* 1.178: the limit falls below 0.8
        let (nb, dir) = criterion_at(&inputs, 1.5, 0.8, Some(1.178)).unwrap();
        assert!(nb < 0.8 && dir == "sink", "{nb}");
        assert_eq!(criterion_at(&inputs, 1.5, 0.8, None), None);
        assert_eq!(criterion_at(&inputs, 1.5, 0.8, Some(0.0)), None);
        // the motion, against the classifier's stagnant limit of 0.25 W_c
        assert_eq!(moved(0.25), "rose");
        assert_eq!(moved(0.2499), "stayed");
        assert_eq!(moved(-0.2499), "stayed");
        assert_eq!(moved(-0.65), "sank");
        assert_eq!(criterion_holds("rise", "rose"), "yes");
        assert_eq!(criterion_holds("sink", "sank"), "yes");
        assert_eq!(criterion_holds("rise", "sank"), "no");
        assert_eq!(criterion_holds("sink", "rose"), "no");
        assert_eq!(criterion_holds("sink", "stayed"), "");
        assert_eq!(criterion_holds("", "rose"), "");
        // the map's regimes as directions: the cone and "ambiguous" give none
        assert_eq!(direction_of("rising_finger"), "rise");
        assert_eq!(direction_of("disintegrating_bubble"), "rise");
        assert_eq!(direction_of("sinking_droplet"), "sink");
        assert_eq!(direction_of("stagnant_cone"), "");
        assert_eq!(direction_of("ambiguous"), "");
    }
}
