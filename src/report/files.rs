//! `--out DIR`: every table as CSV (units in the header, `name [unit]`) and every curve as
//! SVG. Nothing is written without `--out`.

use super::member_plots;
use super::svg::{self, Plot, Scale, Series, Stroke};
use crate::analysis::eigen::modes::ModesResult;
use crate::analysis::frequency::frf::FrfResult;
use crate::analysis::frequency::harmonic::HarmonicResult;
use crate::analysis::nonlinear::equilibria::EquilibriaResult;
use crate::analysis::nonlinear::harmonic_balance::HarmonicBalanceResult;
use crate::analysis::nonlinear::limit_cycle::LimitCycleResult;
use crate::analysis::nonlinear::period::PeriodResult;
use crate::analysis::structure::flexibility::FlexibilityResult;
use crate::analysis::structure::matrices::MatricesResult;
use crate::analysis::structure::r#static::StaticResult;
use crate::analysis::time::spectrum::SpectrumResult;
use crate::analysis::time::transient::TransientResult;
use crate::analysis::Run;
use crate::driver::Outcome;
use crate::units::unit_string;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Modes drawn in a member's shape plot (more crowd it).
const MEMBER_PLOT_MODES: usize = 5;

fn stem(run: &Run, several: bool) -> String {
    let base = run.def.kind.word().to_string();
    match (&run.def.label, several) {
        (Some(l), _) => {
            let clean: String = l
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() {
                        c.to_ascii_lowercase()
                    } else {
                        '-'
                    }
                })
                .collect();
            format!("{base}-{clean}")
        }
        (None, true) => format!("{base}-{}", run.def.number),
        (None, false) => base,
    }
}

/// A number for a CSV cell: 15 significant digits, trailing zeros dropped, so grid times
/// read 7e-1 rather than the shortest round-trip 7.000000000000001e-1 of an accumulated
/// step (15 digits is below any result's own accuracy; an empty cell is a non-finite one).
fn csv_num(x: f64) -> String {
    if !x.is_finite() {
        return String::new();
    }
    let s = format!("{x:.14e}");
    match s.split_once('e') {
        Some((mantissa, exp)) if mantissa.contains('.') => {
            let m = mantissa.trim_end_matches('0').trim_end_matches('.');
            format!("{m}e{exp}")
        }
        _ => s,
    }
}

/// Write the files; returns their paths.
pub fn write(out: &Outcome, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    let mut put = |name: String, text: String| -> std::io::Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, text)?;
        written.push(p);
        Ok(())
    };
    for run in &out.runs {
        let several = out
            .runs
            .iter()
            .filter(|r| r.def.kind == run.def.kind)
            .count()
            > 1;
        let stem = stem(run, several);
        if let Some(r) = run.result::<ModesResult>() {
            let mut s = String::from("mode,w [rad/s],f [Hz],period [s],w^2 [rad^2/s^2],zeta");
            for c in &r.coordinates {
                let _ = write!(s, ",{c} shape");
            }
            s.push('\n');
            for (i, m) in r.modes.iter().enumerate() {
                let period = if m.omega > 0.0 {
                    2.0 * std::f64::consts::PI / m.omega
                } else {
                    f64::INFINITY
                };
                let _ = write!(
                    s,
                    "{},{},{},{},{},{}",
                    i + 1,
                    csv_num(m.omega),
                    csv_num(m.omega / (2.0 * std::f64::consts::PI)),
                    csv_num(period),
                    csv_num(m.omega2),
                    m.zeta.map_or(String::new(), csv_num)
                );
                for v in &m.shape {
                    let _ = write!(s, ",{}", csv_num(*v));
                }
                s.push('\n');
            }
            put(format!("{stem}.csv"), s)?;
            // On a model with members: the first modes' shapes along each member.
            if let Some(model) = out.model.as_ref().filter(|m| !m.members.is_empty()) {
                let curves: Vec<member_plots::Curve> = r
                    .modes
                    .iter()
                    .take(MEMBER_PLOT_MODES)
                    .enumerate()
                    .map(|(i, m)| member_plots::Curve {
                        name: format!(
                            "mode {} ({} Hz)",
                            i + 1,
                            crate::units::format_sig(m.omega / (2.0 * std::f64::consts::PI), 4)
                        ),
                        values: r
                            .coordinates
                            .iter()
                            .map(String::as_str)
                            .zip(m.shape.iter().copied())
                            .chain(
                                r.tied
                                    .iter()
                                    .map(String::as_str)
                                    .zip(m.tied_shape.iter().copied()),
                            )
                            .collect(),
                    })
                    .collect();
                for (member, plot) in
                    member_plots::plots(model, &curves, "mode shapes", "shape (largest 1)", true)
                {
                    put(format!("{stem}-{member}-shapes.svg"), svg::render(&plot))?;
                }
            }
        } else if let Some(r) = run.result::<MatricesResult>() {
            for (name, m) in [("M", &r.m), ("C", &r.c), ("K", &r.k)] {
                let mut s = format!("{name},{}\n", r.coordinates.join(","));
                for (i, c) in r.coordinates.iter().enumerate() {
                    let row: Vec<String> = (0..r.coordinates.len())
                        .map(|j| csv_num(m[(i, j)]))
                        .collect();
                    let _ = writeln!(s, "{c},{}", row.join(","));
                }
                put(format!("{stem}-{name}.csv"), s)?;
            }
        } else if let Some(r) = run.result::<SpectrumResult>() {
            let mut s = String::from("t0/Tn");
            for z in &r.zetas {
                let _ = write!(s, ",displacement zeta={z},force zeta={z}");
            }
            s.push('\n');
            for (i, ratio) in r.ratios.iter().enumerate() {
                let _ = write!(s, "{}", csv_num(*ratio));
                for j in 0..r.zetas.len() {
                    let _ = write!(
                        s,
                        ",{},{}",
                        csv_num(r.displacement[j][i]),
                        csv_num(r.force[j][i])
                    );
                }
                s.push('\n');
            }
            put(format!("{stem}.csv"), s)?;
            for (name, data, label) in [
                ("displacement", &r.displacement, "k x_max / F0"),
                ("force", &r.force, "F_T,max / F0"),
            ] {
                let plot = Plot {
                    dots: Vec::new(),
                    title: format!("response spectrum of {}: {label}", r.pulse),
                    x_label: "t0 / Tn".into(),
                    y_label: label.into(),
                    x_scale: Scale::Linear,
                    y_scale: Scale::Linear,
                    series: r
                        .zetas
                        .iter()
                        .zip(data.iter())
                        .map(|(z, d)| Series {
                            color: None,
                            stroke: Default::default(),
                            name: format!("zeta = {}", crate::units::format_sig(*z, 3)),
                            points: r.ratios.iter().copied().zip(d.iter().copied()).collect(),
                        })
                        .collect(),
                    markers: r
                        .model
                        .map(|m| vec![(m.0, "this model".to_string())])
                        .unwrap_or_default(),
                };
                put(format!("{stem}-{name}.svg"), svg::render(&plot))?;
            }
        } else if let Some(r) = run.result::<crate::analysis::study::sweep::SweepResult>() {
            let p = &r.parameter;
            let mut s = format!("{} [{}]", p.name, crate::units::unit_string(p.dim));
            // Each item's unit from its first value (an item keeps one unit over a sweep).
            let units: Vec<String> = (0..r.items.len())
                .map(|k| {
                    r.rows
                        .iter()
                        .find_map(|row| row[k].as_ref().ok().map(|(_, d)| unit_string(*d)))
                        .unwrap_or_default()
                })
                .collect();
            for (item, u) in r.items.iter().zip(&units) {
                let _ = write!(s, ",{item} [{u}]");
            }
            s.push('\n');
            for (x, row) in r.values.iter().zip(&r.rows) {
                let _ = write!(s, "{}", csv_num(*x));
                for v in row {
                    match v {
                        Ok((y, _)) => {
                            let _ = write!(s, ",{}", csv_num(*y));
                        }
                        Err(_) => s.push_str(",failed"),
                    }
                }
                s.push('\n');
            }
            put(format!("{stem}.csv"), s)?;
            // One plot per item: items of different units share no axis.
            for (k, (item, u)) in r.items.iter().zip(&units).enumerate() {
                let points: Vec<(f64, f64)> = r
                    .values
                    .iter()
                    .zip(&r.rows)
                    .filter_map(|(x, row)| row[k].as_ref().ok().map(|(y, _)| (*x, *y)))
                    .collect();
                let plot = Plot {
                    title: format!("{item} against {}", p.name),
                    x_label: format!("{} [{}]", p.name, unit_string(p.dim)),
                    y_label: format!("{item} [{u}]"),
                    x_scale: if r.log { Scale::Log } else { Scale::Linear },
                    y_scale: Scale::Linear,
                    series: vec![Series {
                        color: None,
                        stroke: Default::default(),
                        name: item.clone(),
                        points,
                    }],
                    markers: Vec::new(),
                    dots: Vec::new(),
                };
                put(format!("{stem}-{}.svg", k + 1), svg::render(&plot))?;
            }
        } else if let Some(r) = run.result::<EquilibriaResult>() {
            let mut s = String::from("equilibrium");
            for c in &r.coordinates {
                let _ = write!(s, ",{c}");
            }
            s.push_str(",type\n");
            for (i, e) in r.equilibria.iter().enumerate() {
                let _ = write!(s, "{}", i + 1);
                for x in &e.position {
                    let _ = write!(s, ",{}", csv_num(*x));
                }
                let _ = writeln!(s, ",{}", e.kind.word());
            }
            put(format!("{stem}.csv"), s)?;
            if let (Some(p), Some(c)) = (&r.portrait, r.coordinates.first()) {
                let clip = |pts: &[(f64, f64)]| -> Vec<(f64, f64)> {
                    pts.iter()
                        .copied()
                        .filter(|(x, v)| *x >= p.x.0 && *x <= p.x.1 && *v >= p.v.0 && *v <= p.v.1)
                        .collect()
                };
                let mut series: Vec<Series> = p
                    .trajectories
                    .iter()
                    .map(|t| Series {
                        color: None,
                        stroke: Default::default(),
                        name: String::new(),
                        points: clip(t),
                    })
                    .collect();
                series.extend(p.separatrices.iter().enumerate().map(|(k, t)| Series {
                    color: None,
                    stroke: Default::default(),
                    name: if k == 0 {
                        "separatrices".into()
                    } else {
                        String::new()
                    },
                    points: clip(t),
                }));
                let plot = Plot {
                    title: format!("phase portrait of {c}"),
                    x_label: c.to_string(),
                    y_label: format!("{c}'"),
                    x_scale: Scale::Linear,
                    y_scale: Scale::Linear,
                    series,
                    markers: Vec::new(),
                    dots: r
                        .equilibria
                        .iter()
                        .map(|e| (e.position[0], 0.0, e.kind.word().to_string()))
                        .collect(),
                };
                put(format!("{stem}-phase-portrait.svg"), svg::render(&plot))?;
            }
        } else if let Some(r) = run.result::<PeriodResult>() {
            let mut s = String::from("amplitude,period [s],frequency [rad/s],lindstedt [rad/s]\n");
            for ((a, p), l) in r.amplitudes.iter().zip(&r.periods).zip(&r.lindstedt) {
                let _ = writeln!(
                    s,
                    "{},{},{},{}",
                    csv_num(*a),
                    csv_num(*p),
                    csv_num(std::f64::consts::TAU / p),
                    csv_num(*l)
                );
            }
            put(format!("{stem}.csv"), s)?;
            let exact: Vec<(f64, f64)> = r
                .amplitudes
                .iter()
                .zip(&r.periods)
                .map(|(a, p)| (*a, std::f64::consts::TAU / p))
                .collect();
            let plot = Plot {
                title: format!("backbone of {}: frequency against amplitude", r.coordinate),
                x_label: format!("release amplitude of {}", r.coordinate),
                y_label: "frequency (rad/s)".into(),
                x_scale: Scale::Linear,
                y_scale: Scale::Linear,
                series: vec![
                    Series {
                        color: None,
                        stroke: Default::default(),
                        name: "exact".into(),
                        points: exact,
                    },
                    Series {
                        color: None,
                        stroke: Default::default(),
                        name: "Lindstedt-Poincare".into(),
                        points: r
                            .amplitudes
                            .iter()
                            .copied()
                            .zip(r.lindstedt.iter().copied())
                            .collect(),
                    },
                ],
                markers: Vec::new(),
                dots: Vec::new(),
            };
            put(format!("{stem}-backbone.svg"), svg::render(&plot))?;
        } else if let Some(r) = run.result::<LimitCycleResult>() {
            if let Some(c) = r.coordinates.first() {
                let mut s = format!("{c},{c}'\n");
                for (x, v) in &r.orbit {
                    let _ = writeln!(s, "{},{}", csv_num(*x), csv_num(*v));
                }
                put(format!("{stem}.csv"), s)?;
                let plot = Plot {
                    title: format!("limit cycle in the phase plane of {c}"),
                    x_label: c.to_string(),
                    y_label: format!("{c}'"),
                    x_scale: Scale::Linear,
                    y_scale: Scale::Linear,
                    series: vec![Series {
                        color: None,
                        stroke: Default::default(),
                        name: "cycle".into(),
                        points: r.orbit.clone(),
                    }],
                    markers: Vec::new(),
                    dots: Vec::new(),
                };
                put(format!("{stem}-phase-plane.svg"), svg::render(&plot))?;
            }
        } else if let Some(r) = run.result::<HarmonicBalanceResult>() {
            let unit = unit_string(r.kind.dim());
            let mut s = format!(
                "frequency [rad/s],{} amplitude [{unit}],largest |mu|,stable\n",
                r.output
            );
            for p in &r.points {
                let _ = writeln!(
                    s,
                    "{},{},{},{}",
                    csv_num(p.w),
                    csv_num(p.amplitude),
                    csv_num(p.multiplier),
                    u8::from(p.stable)
                );
            }
            put(format!("{stem}.csv"), s)?;
            put(format!("{stem}.svg"), svg::render(&hb_plot(r)))?;
        } else if let Some(r) = run.result::<FlexibilityResult>() {
            if let Some(a) = &r.a {
                let mut s = format!("A,{}\n", r.coordinates.join(","));
                for (i, c) in r.coordinates.iter().enumerate() {
                    let row: Vec<String> = (0..r.coordinates.len())
                        .map(|j| csv_num(a[(i, j)]))
                        .collect();
                    let _ = writeln!(s, "{c},{}", row.join(","));
                }
                put(format!("{stem}-A.csv"), s)?;
            }
        } else if let Some(r) = run.result::<StaticResult>() {
            let mut s = String::from("coordinate,displacement,unit\n");
            for (i, c) in r.coordinates.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "{c},{},{}",
                    csv_num(r.displacement[i]),
                    unit_string(r.kinds[i].dim())
                );
            }
            put(format!("{stem}.csv"), s)?;
            // On a model with members: the deflected shape along each member.
            if let Some(model) = out.model.as_ref().filter(|m| !m.members.is_empty()) {
                let curves = [member_plots::Curve {
                    name: "static deflection".into(),
                    values: r
                        .coordinates
                        .iter()
                        .map(String::as_str)
                        .zip(r.displacement.iter().copied())
                        .collect(),
                }];
                for (member, plot) in member_plots::plots(
                    model,
                    &curves,
                    "static deflection",
                    "field (m, or rad for a shaft)",
                    false,
                ) {
                    put(format!("{stem}-{member}.svg"), svg::render(&plot))?;
                }
            }
        } else if let Some(h) = run
            .result::<HarmonicResult>()
            .filter(|h| h.one_dof.is_some())
        {
            let mut s = String::from("quantity,value,unit\n");
            for (name, node) in &run.quantities.0 {
                flatten(&mut s, name, node);
            }
            put(format!("{stem}.csv"), s)?;
            if let Some(o) = &h.one_dof {
                for (name, plot) in response_curves(o.r, o.zeta) {
                    put(format!("{stem}-{name}.svg"), svg::render(&plot))?;
                }
            }
        } else if let Some(r) = run.result::<TransientResult>() {
            let mut s = String::from("t [s]");
            for (i, c) in r.coordinates.iter().enumerate() {
                let u = unit_string(r.kinds[i].dim());
                let _ = write!(
                    s,
                    ",{c} [{u}],{c}' [{}]",
                    unit_string(r.kinds[i].dim().div(crate::units::Dim::TIME))
                );
            }
            s.push('\n');
            for (t, x, v) in &r.history {
                let _ = write!(s, "{}", csv_num(*t));
                for i in 0..x.len() {
                    let _ = write!(s, ",{},{}", csv_num(x[i]), csv_num(v[i]));
                }
                s.push('\n');
            }
            put(format!("{stem}.csv"), s)?;
            let series = r
                .coordinates
                .iter()
                .enumerate()
                .map(|(i, c)| Series {
                    color: None,
                    stroke: Default::default(),
                    name: c.clone(),
                    points: r.history.iter().map(|(t, x, _)| (*t, x[i])).collect(),
                })
                .collect();
            let plot = Plot {
                title: "displacement histories".into(),
                x_label: "t (s)".into(),
                y_label: "x (m or rad)".into(),
                x_scale: Scale::Linear,
                y_scale: Scale::Linear,
                series,
                markers: Vec::new(),
                dots: Vec::new(),
            };
            put(format!("{stem}.svg"), svg::render(&plot))?;
            if let Some(c) = r.coordinates.first() {
                let phase = Plot {
                    title: format!("phase plane of {c}"),
                    x_label: c.to_string(),
                    y_label: format!("{c}'"),
                    x_scale: Scale::Linear,
                    y_scale: Scale::Linear,
                    series: vec![Series {
                        color: None,
                        stroke: Default::default(),
                        name: c.clone(),
                        points: r.history.iter().map(|(_, x, v)| (x[0], v[0])).collect(),
                    }],
                    markers: Vec::new(),
                    dots: Vec::new(),
                };
                put(format!("{stem}-phase-plane.svg"), svg::render(&phase))?;
            }
        } else if let Some(r) = run.result::<FrfResult>() {
            let hu = unit_string(r.h_dim);
            let mut s = format!("w [rad/s],f [Hz],|H| [{hu}],phase lag [deg],re [{hu}],im [{hu}]");
            if r.input_amplitude.is_some() {
                let _ = write!(s, ",amplitude [{}]", unit_string(r.out_dim));
            }
            s.push('\n');
            for (i, (w, h)) in r.omegas.iter().zip(&r.h).enumerate() {
                let _ = write!(
                    s,
                    "{},{},{},{},{},{}",
                    csv_num(*w),
                    csv_num(w / (2.0 * std::f64::consts::PI)),
                    csv_num(h.norm()),
                    csv_num(-h.im.atan2(h.re).to_degrees()),
                    csv_num(h.re),
                    csv_num(h.im)
                );
                if let Some(a) = &r.input_amplitude {
                    let _ = write!(s, ",{}", csv_num(h.norm() * a[i]));
                }
                s.push('\n');
            }
            put(format!("{stem}.csv"), s)?;
            let markers: Vec<(f64, String)> = r
                .natural
                .iter()
                .enumerate()
                .map(|(i, w)| (*w, format!("w{}", i + 1)))
                .collect();
            let x_scale = if r.spacing_log {
                Scale::Log
            } else {
                Scale::Linear
            };
            let mag = Plot {
                title: format!("{} of {} per unit {}", r.quantity.word(), r.output, r.input),
                x_label: "w (rad/s)".into(),
                y_label: format!("|H| ({hu})"),
                x_scale,
                y_scale: Scale::Log,
                series: vec![Series {
                    color: None,
                    stroke: Default::default(),
                    name: "|H|".into(),
                    points: r
                        .omegas
                        .iter()
                        .zip(&r.h)
                        .map(|(w, h)| (*w, h.norm()))
                        .collect(),
                }],
                markers: markers.clone(),
                dots: Vec::new(),
            };
            put(format!("{stem}.svg"), svg::render(&mag))?;
            let phase = Plot {
                title: format!("phase lag of {} behind {}", r.output, r.input),
                x_label: "w (rad/s)".into(),
                y_label: "phase lag (deg)".into(),
                x_scale,
                y_scale: Scale::Linear,
                series: vec![Series {
                    color: None,
                    stroke: Default::default(),
                    name: "lag".into(),
                    points: r
                        .omegas
                        .iter()
                        .zip(&r.h)
                        .map(|(w, h)| (*w, -h.im.atan2(h.re).to_degrees()))
                        .collect(),
                }],
                markers,
                dots: Vec::new(),
            };
            put(format!("{stem}-phase.svg"), svg::render(&phase))?;
        } else {
            let mut s = String::from("quantity,value,unit\n");
            for (name, node) in &run.quantities.0 {
                flatten(&mut s, name, node);
            }
            put(format!("{stem}.csv"), s)?;
        }
    }
    Ok(written)
}

/// A named response function of (r, zeta) with its title.
type Curve = (&'static str, &'static str, Box<dyn Fn(f64, f64) -> f64>);

/// M(r, zeta), Lambda(r, zeta) and T(r, zeta) for a family of damping ratios and the
/// model's own, with the operating r marked (capabilities §0).
fn response_curves(r_op: f64, zeta: f64) -> Vec<(&'static str, Plot)> {
    let mut zetas = vec![0.05, 0.1, 0.2, 0.5, 1.0];
    if !zetas.iter().any(|z| (z - zeta).abs() < 1e-9) {
        zetas.insert(0, zeta);
    }
    let rmax = (r_op * 1.5).clamp(3.0, 10.0);
    let rs: Vec<f64> = (0..=600).map(|i| rmax * i as f64 / 600.0).collect();
    let m = |r: f64, z: f64| 1.0 / ((1.0 - r * r).powi(2) + (2.0 * z * r).powi(2)).sqrt();
    let curves: [Curve; 3] = [
        (
            "M",
            "magnification M = 1/sqrt((1-r^2)^2 + (2 zeta r)^2)",
            Box::new(m),
        ),
        (
            "Lambda",
            "Lambda = r^2 M (unbalance, relative base motion)",
            Box::new(move |r, z| r * r * m(r, z)),
        ),
        (
            "T",
            "transmissibility T = sqrt(1 + (2 zeta r)^2) M",
            Box::new(move |r, z| (1.0 + (2.0 * z * r).powi(2)).sqrt() * m(r, z)),
        ),
    ];
    curves
        .into_iter()
        .map(|(name, title, f)| {
            let series = zetas
                .iter()
                .map(|&z| Series {
                    color: None,
                    stroke: Default::default(),
                    name: format!(
                        "zeta = {}{}",
                        crate::units::format_sig(z, 3),
                        if (z - zeta).abs() < 1e-9 {
                            " (model)"
                        } else {
                            ""
                        }
                    ),
                    // Cap the undamped peak so the axis stays readable.
                    points: rs.iter().map(|&r| (r, f(r, z).min(50.0))).collect(),
                })
                .collect();
            (
                name,
                Plot {
                    title: title.to_string(),
                    x_label: "r = w / w_n".into(),
                    y_label: name.into(),
                    x_scale: Scale::Linear,
                    y_scale: Scale::Log,
                    series,
                    markers: vec![(r_op, format!("r = {}", crate::units::format_sig(r_op, 4)))],
                    dots: Vec::new(),
                },
            )
        })
        .collect()
}

fn flatten(s: &mut String, prefix: &str, node: &crate::analysis::Node) {
    use crate::analysis::Node;
    match node {
        Node::Value { value, dim } => {
            let _ = writeln!(s, "{prefix},{},{}", csv_num(*value), unit_string(*dim));
        }
        Node::Text(t) => {
            let _ = writeln!(s, "{prefix},{t},");
        }
        Node::List { items, labels } => {
            for (i, it) in items.iter().enumerate() {
                let key = match labels {
                    Some(l) => format!("{prefix}[{}]", l[i]),
                    None => format!("{prefix}[{}]", i + 1),
                };
                flatten(s, &key, it);
            }
        }
        Node::Solutions { values, dim } => {
            let unit = unit_string(*dim);
            for (i, v) in values.iter().enumerate() {
                let _ = writeln!(s, "{prefix}[{}],{},{unit}", i + 1, csv_num(*v));
            }
        }
        // A curve's points are its own CSV file's (`harmonic_balance.csv`), not rows here.
        Node::Curve(_) => {}
        Node::Matrix {
            rows,
            cols,
            values,
            dim,
        } => {
            let unit = unit_string(*dim);
            for i in 0..*rows {
                for (j, c) in cols.iter().enumerate() {
                    let v = values.get(i * cols.len() + j).copied().unwrap_or(f64::NAN);
                    let _ = writeln!(s, "{prefix}[{}][{c}],{},{unit}", i + 1, csv_num(v));
                }
            }
        }
    }
}

/// The amplitude-frequency curve of a harmonic balance: each run of stable points solid,
/// each unstable one dashed (one legend entry each), the folds and the peak marked.
fn hb_plot(r: &HarmonicBalanceResult) -> Plot {
    let mut series: Vec<Series> = Vec::new();
    let (mut named_stable, mut named_unstable) = (false, false);
    let mut start = 0;
    let pts = &r.points;
    while start < pts.len() {
        let stable = pts[start].stable;
        let mut end = start;
        while end + 1 < pts.len() && pts[end + 1].stable == stable {
            end += 1;
        }
        // Each run ends where the next begins, so the curve has no gap.
        let upto = (end + 1).min(pts.len() - 1);
        let points = pts[start..=upto]
            .iter()
            .map(|p| (p.w, p.amplitude))
            .collect();
        let named = if stable {
            &mut named_stable
        } else {
            &mut named_unstable
        };
        let name = if *named {
            String::new()
        } else {
            *named = true;
            if stable { "stable" } else { "unstable" }.to_string()
        };
        series.push(Series {
            color: Some(if stable { 0 } else { 1 }),
            stroke: if stable {
                Stroke::Solid
            } else {
                Stroke::Dashed
            },
            name,
            points,
        });
        start = end + 1;
    }
    if !r.backbone.is_empty() {
        series.push(Series {
            color: Some(2),
            stroke: Stroke::Solid,
            name: "backbone".into(),
            points: r.backbone.clone(),
        });
    }
    // The jumps labelled as such; the peak beside the jump down is one dot with both names.
    let label = |w: f64| {
        let is = |f: &Option<_>| {
            f.as_ref()
                .is_some_and(|f: &crate::analysis::nonlinear::harmonic_balance::Fold| f.w == w)
        };
        if is(&r.jump_down) {
            "jump down"
        } else if is(&r.jump_up) {
            "jump up"
        } else {
            "fold"
        }
    };
    let mut dots: Vec<(f64, f64, String)> = r
        .folds
        .iter()
        .map(|f| (f.w, f.amplitude, label(f.w).to_string()))
        .collect();
    if r.peak.0.is_finite() {
        let span_w = (r.to - r.from).abs().max(f64::MIN_POSITIVE);
        let span_a = r.peak.0.abs().max(f64::MIN_POSITIVE);
        match dots.iter_mut().find(|d| {
            (d.0 - r.peak.1).abs() < 0.02 * span_w && (d.1 - r.peak.0).abs() < 0.02 * span_a
        }) {
            Some(d) => d.2 = format!("peak, {}", d.2),
            None => dots.push((r.peak.1, r.peak.0, "peak".into())),
        }
    }
    Plot {
        title: format!(
            "harmonic balance: {} driven by {} ({} harmonic{})",
            r.output,
            r.input,
            r.harmonics,
            if r.harmonics == 1 { "" } else { "s" }
        ),
        x_label: "frequency (rad/s)".into(),
        y_label: format!("amplitude of {} ({})", r.output, unit_string(r.kind.dim())),
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        series,
        markers: Vec::new(),
        dots,
    }
}

#[cfg(test)]
mod tests {
    use super::csv_num;

    #[test]
    fn csv_numbers_keep_15_digits_without_trailing_zeros() {
        assert_eq!(csv_num(0.7000000000000001), "7e-1");
        assert_eq!(csv_num(0.0), "0e0");
        assert_eq!(csv_num(-1234.5), "-1.2345e3");
        assert_eq!(csv_num(2.744350416832837e-2), "2.74435041683284e-2");
        assert_eq!(csv_num(f64::NAN), "");
        assert!(
            (csv_num(std::f64::consts::PI).parse::<f64>().unwrap() - std::f64::consts::PI).abs()
                < 1e-14
        );
    }
}
