//! The text report: 4 significant figures, units on every number, the normalization stated
//! on every mode table, residuals as bounds.

use super::nonlinear_text::{equilibria, harmonic_balance, limit_cycle, period};
use super::table::Table;
use crate::analysis::eigen::convergence::ConvergenceResult;
use crate::analysis::eigen::modes::{DampingForm, ModesResult};
use crate::analysis::frequency::frf::FrfResult;
use crate::analysis::frequency::harmonic::HarmonicResult;
use crate::analysis::frequency::superposition::SuperposedResult;
use crate::analysis::nonlinear::equilibria::EquilibriaResult;
use crate::analysis::nonlinear::harmonic_balance::HarmonicBalanceResult;
use crate::analysis::nonlinear::limit_cycle::LimitCycleResult;
use crate::analysis::nonlinear::period::PeriodResult;
use crate::analysis::structure::equivalent::{Contribution, EquivalentResult};
use crate::analysis::structure::flexibility::FlexibilityResult;
use crate::analysis::structure::matrices::{entry_dim, MatricesResult};
use crate::analysis::structure::r#static::StaticResult;
use crate::analysis::study::design::DesignResult;
use crate::analysis::study::sweep::SweepResult;
use crate::analysis::time::spectrum::SpectrumResult;
use crate::analysis::time::transient::TransientResult;
use crate::driver::Outcome;
use crate::model::CoordKind;
use crate::units::{format_quantity, format_sig, unit_string, Dim, Quantity};
use std::any::Any;
use std::fmt::Write;

const SIG: usize = 4;
const HZ: Dim = Dim::HERTZ;

/// The text renderer of each result type, one line each: a new analysis's result adds its
/// line here.
fn render_result(s: &mut String, result: &dyn Any) -> bool {
    macro_rules! renderers {
        ($($ty:ty => $f:ident),+ $(,)?) => {
            $(if let Some(r) = result.downcast_ref::<$ty>() {
                $f(s, r);
                return true;
            })+
        };
    }
    renderers! {
        ModesResult => modes,
        ConvergenceResult => convergence,
        MatricesResult => matrices,
        StaticResult => statics,
        EquivalentResult => equivalent,
        HarmonicResult => harmonic,
        FrfResult => frf,
        SuperposedResult => superposed,
        TransientResult => transient,
        FlexibilityResult => flexibility,
        SpectrumResult => spectrum,
        DesignResult => design,
        SweepResult => sweep,
        EquilibriaResult => equilibria,
        PeriodResult => period,
        LimitCycleResult => limit_cycle,
        HarmonicBalanceResult => harmonic_balance,
    }
    false
}

fn q(v: f64, d: Dim) -> String {
    format_quantity(Quantity::new(v, d))
}

fn num(v: f64) -> String {
    format_sig(v, SIG)
}

/// A residual as a bound, so reports do not churn on the last bits.
pub fn residual_bound(r: f64) -> String {
    for e in [-14, -13, -12, -11, -10, -9, -8, -7, -6] {
        if r < 10f64.powi(e) {
            return format!("< 1e{e}");
        }
    }
    format_sig(r, 2)
}

pub fn render(out: &Outcome) -> String {
    let mut s = String::new();
    let Some(program) = &out.program else {
        return s;
    };
    if let Some(t) = &program.title {
        let _ = writeln!(s, "model \"{t}\"");
    }
    if let Some(a) = &out.assembled {
        // A large model's header names the first and the last few coordinates: the full
        // list of thousands is one unreadable line (the JSON output keeps every one).
        const LISTED: usize = 24;
        let named = |d: &crate::assembly::DofInfo| format!("{} ({})", d.name, d.kind.word());
        let n = a.dofs.len();
        let list = if n <= LISTED {
            a.dofs.iter().map(named).collect::<Vec<_>>().join(", ")
        } else {
            let head: Vec<String> = a.dofs[..LISTED / 2].iter().map(named).collect();
            let tail: Vec<String> = a.dofs[n - 4..].iter().map(named).collect();
            format!(
                "{}, ... ({} more) ..., {}",
                head.join(", "),
                n - LISTED / 2 - 4,
                tail.join(", ")
            )
        };
        let _ = writeln!(s, "{n} coordinate{}: {list}", if n == 1 { "" } else { "s" },);
        if let Some(t) = &a.transformation {
            let by_constrain: Vec<&str> = t
                .eliminated
                .iter()
                .zip(&t.by)
                .filter(|(_, b)| b.as_str() == "constrain")
                .map(|(n, _)| n.as_str())
                .collect();
            if !by_constrain.is_empty() {
                let _ = writeln!(s, "eliminated by constrain: {}", by_constrain.join(", "));
            }
            for (b, r) in t.by.iter().zip(&t.relations) {
                if b != "constrain" {
                    let _ = writeln!(s, "eliminated by {b}: {r}");
                }
            }
        }
        if let Some(m) = &out.model {
            if !m.from_weight.is_empty() {
                let list: Vec<String> = m
                    .from_weight
                    .iter()
                    .map(|(n, w)| {
                        format!(
                            "{n} = {} / g = {}",
                            q(*w, Dim::FORCE),
                            q(w / m.g, Dim::MASS)
                        )
                    })
                    .collect();
                let _ = writeln!(
                    s,
                    "masses from weight with g = {}{}: {}",
                    q(m.g, Dim::new(0, 1, -2, 0)),
                    if m.g_set_in_file {
                        " (set in the file)"
                    } else {
                        ""
                    },
                    list.join(", ")
                );
            }
        }
    }
    for show in &program.shows {
        for (text, v) in &show.items {
            let _ = writeln!(s, "show {text} = {}", v.value.describe());
        }
    }
    for run in &out.runs {
        s.push('\n');
        let _ = writeln!(s, "== {} ==", run.title);
        if !render_result(&mut s, run.result_any()) {
            // Every registered analysis's result has a renderer below; one without is a
            // bug, said as such rather than left blank.
            let _ = writeln!(s, "  internal error: no text renderer for this result");
        }
        for u in &run.untrusted {
            let _ = writeln!(s, "  NOT TRUSTED: {u}");
        }
    }
    if !out.expects.is_empty() {
        s.push('\n');
        let _ = writeln!(s, "== expect ==");
        for e in &out.expects {
            let _ = writeln!(
                s,
                "  {} {} = {} (expected {}{})",
                if e.passed { "ok  " } else { "FAIL" },
                e.path,
                e.actual_shown(),
                e.expected_shown(),
                e.within_shown()
            );
            let _ = &e.tolerance;
        }
        let failed = out.failed_expects();
        let _ = writeln!(
            s,
            "  {} passed, {} failed",
            out.expects.len() - failed,
            failed
        );
    }
    s
}

fn modes(s: &mut String, r: &ModesResult) {
    let mut t = Table::new(vec![
        vec![
            "mode".into(),
            "w".into(),
            "f".into(),
            "period".into(),
            "w^2".into(),
            "".into(),
        ],
        vec![
            "".into(),
            "rad/s".into(),
            "Hz".into(),
            "s".into(),
            "rad^2/s^2".into(),
            "".into(),
        ],
    ]);
    for (i, m) in r.modes.iter().enumerate() {
        let note = if m.rigid {
            "rigid-body".to_string()
        } else if let Some(g) = m.growth {
            format!("unstable, grows as e^({} t)", num(g))
        } else {
            String::new()
        };
        let (w, f, p) = if m.omega > 0.0 {
            (
                num(m.omega),
                num(m.omega / (2.0 * std::f64::consts::PI)),
                num(2.0 * std::f64::consts::PI / m.omega),
            )
        } else {
            (
                "0".into(),
                "0".into(),
                if m.growth.is_some() {
                    "-".into()
                } else {
                    "inf".into()
                },
            )
        };
        t.row(vec![format!("{}", i + 1), w, f, p, num(m.omega2), note]);
    }
    s.push_str(&t.render("  "));
    if let Some(route) = &r.route {
        let _ = writeln!(s, "  {route}");
    }
    let rows = r.coordinates.len() + r.tied.len();
    if r.modes.len() > SHAPES_IN_TEXT || rows > SHAPES_IN_TEXT {
        // A table of n modes by n coordinates is n^2 numbers (4 million for 2,000 masses),
        // and 10 shapes of a 100,000-coordinate model are a million: tens of megabytes no
        // one reads. The frequencies stay; the shapes are in the files.
        let _ = writeln!(
            s,
            "  mode shapes ({}): {} modes of {rows} coordinates, left out of the text report \
             (more than {SHAPES_IN_TEXT} of either); `--out DIR` writes them as CSV, \
             `--format json` reports them, and `expect modes.shape[i][coordinate]` reads them",
            r.normalization.describe(),
            r.modes.len(),
        );
    } else {
        shapes(s, r);
    }
    modes_tail(s, r);
}

/// The most mode shapes, or coordinates of a shape, the text report prints as a table.
pub const SHAPES_IN_TEXT: usize = 300;

fn shapes(s: &mut String, r: &ModesResult) {
    let _ = writeln!(s, "  mode shapes ({}):", r.normalization.describe());
    let mut header = vec!["coordinate".to_string()];
    header.extend((1..=r.modes.len()).map(|i| format!("{i}")));
    let mut t = Table::new(vec![header]);
    // Each shape's largest entry, once (not per cell): entries below 1e-9 of it print as 0.
    let largest: Vec<f64> = r
        .modes
        .iter()
        .map(|m| m.shape.iter().fold(0.0f64, |a, x| a.max(x.abs())))
        .collect();
    for (ci, c) in r.coordinates.iter().enumerate() {
        let mut row = vec![c.clone()];
        for (m, largest) in r.modes.iter().zip(&largest) {
            let v = m.shape[ci];
            row.push(if v.abs() <= 1e-9 * largest {
                "0".into()
            } else {
                num(v)
            });
        }
        t.row(row);
    }
    // The coordinates ties and constraints eliminated, from the kept ones.
    for (ci, c) in r.tied.iter().enumerate() {
        let mut row = vec![format!("{c} (tied)")];
        for (m, largest) in r.modes.iter().zip(&largest) {
            let v = m.tied_shape.get(ci).copied().unwrap_or(0.0);
            row.push(if v.abs() <= 1e-9 * largest {
                "0".into()
            } else {
                num(v)
            });
        }
        t.row(row);
    }
    s.push_str(&t.render("  "));
}

fn modes_tail(s: &mut String, r: &ModesResult) {
    match &r.damping {
        DampingForm::None => {}
        DampingForm::Proportional(src) => {
            let _ = writeln!(s, "  damping (proportional, from {src}):");
            let mut t = Table::new(vec![
                vec!["mode".into(), "zeta".into(), "w_d".into()],
                vec!["".into(), "".into(), "rad/s".into()],
            ]);
            for (i, m) in r.modes.iter().enumerate() {
                t.row(vec![
                    format!("{}", i + 1),
                    m.zeta.map_or("-".into(), num),
                    m.damped.map_or("-".into(), |w| {
                        if m.zeta.is_some_and(|z| z >= 1.0) {
                            "overdamped".into()
                        } else {
                            num(w)
                        }
                    }),
                ]);
            }
            s.push_str(&t.render("  "));
        }
        DampingForm::General => {
            let _ = writeln!(s, "  damping (non-proportional: state-space eigenvalues s = -zeta w_n +- i w_d, state [x, x']):");
            let mut t = Table::new(vec![
                vec![
                    "mode".into(),
                    "w_n".into(),
                    "zeta".into(),
                    "w_d".into(),
                    "decay".into(),
                ],
                vec![
                    "".into(),
                    "rad/s".into(),
                    "".into(),
                    "rad/s".into(),
                    "1/s".into(),
                ],
            ]);
            for (i, d) in r.damped.iter().enumerate() {
                t.row(vec![
                    format!("{}", i + 1),
                    num(d.omega_n),
                    num(d.zeta),
                    num(d.omega_d),
                    num(d.decay),
                ]);
            }
            s.push_str(&t.render("  "));
            if !r.real_roots.is_empty() {
                let roots: Vec<String> = r.real_roots.iter().map(|x| num(*x)).collect();
                let _ = writeln!(s, "  non-oscillating roots (1/s): {}", roots.join(", "));
            }
        }
    }
    if let Some(l) = &r.loss_factors {
        let v: Vec<String> = l.iter().take(r.modes.len()).map(|x| num(*x)).collect();
        let _ = writeln!(s, "  hysteretic loss factor per mode: {}", v.join(", "));
    }
    if !r.condensed.is_empty() {
        let _ = writeln!(
            s,
            "  condensed (massless, springs only): {}",
            r.condensed.join(", ")
        );
    }
    if !r.first_order.is_empty() {
        let _ = writeln!(
            s,
            "  first-order states (massless, held by a damper): {}",
            r.first_order.join(", ")
        );
    }
    let _ = writeln!(s, "  eigen-residual {}", residual_bound(r.max_residual));
    if let Some(m) = &r.method {
        method_report(s, m);
    }
}

fn method_report(s: &mut String, m: &crate::analysis::eigen::methods::MethodReport) {
    let w = Dim::new(0, 0, -1, 1);
    let name = match m.method.as_str() {
        "iteration" => "matrix iteration (power method on the dynamic matrix)",
        "stodola" => "Stodola's method (deflections under the inertia loads)",
        "highest" => "matrix iteration on M^-1 K (the highest mode)",
        "holzer" => "Holzer's method (residual torque over a frequency scan)",
        "dunkerley" => "Dunkerley's estimate 1/w1^2 ~ sum a_ii m_i (a lower bound)",
        "rayleigh" => "Rayleigh's quotient x^T K x / x^T M x (an upper bound)",
        other => other,
    };
    if let Some(rz) = &m.ritz {
        let title = if m.method == "rayleigh" {
            "Rayleigh's quotient of a trial shape (an upper bound)"
        } else {
            "Rayleigh-Ritz (upper bounds, mode by mode)"
        };
        let extra = if rz.extra > 0 {
            format!(
                ", with the {} coordinate{} off it",
                rz.extra,
                if rz.extra == 1 { "" } else { "s" }
            )
        } else {
            String::new()
        };
        let _ = writeln!(s, "  {title}: {} along `{}`{extra}", rz.basis, rz.member);
        let mut t = Table::new(vec![vec![
            "mode".into(),
            "estimate".into(),
            "exact".into(),
            "error".into(),
        ]]);
        for (i, ((e, x), err)) in rz
            .estimates
            .iter()
            .zip(&rz.exacts)
            .zip(rz.errors())
            .enumerate()
        {
            t.row(vec![
                format!("{}", i + 1),
                q(*e, w),
                q(*x, w),
                if err.is_nan() {
                    "-".into()
                } else {
                    format!("{err:.3e}")
                },
            ]);
        }
        s.push_str(&t.render("  "));
        return;
    }
    let _ = writeln!(s, "  {name}:");
    if let Some(it) = &m.iteration {
        if let Some(d) = &m.iterated {
            let _ = writeln!(s, "  iterated matrix:");
            matrix_plain(s, "D", &m.coordinates, d);
        }
        if let Some(sw) = &it.sweep {
            let _ = writeln!(s, "  sweeping matrix (orthogonal to the lower modes):");
            matrix_plain(s, "S", &m.coordinates, sw);
        }
        let mut header = vec!["iterate".to_string()];
        header.extend(m.coordinates.iter().cloned());
        header.push("scale".into());
        let mut t = Table::new(vec![header]);
        let shown: Vec<(usize, &crate::numerics::classical::Iterate)> =
            if m.trace || it.iterates.len() <= 12 {
                it.iterates.iter().enumerate().collect()
            } else {
                let n = it.iterates.len();
                it.iterates
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i < 5 || *i + 3 >= n)
                    .collect()
            };
        for (i, iter) in shown {
            let mut row = vec![format!("{}", i + 1)];
            row.extend(iter.vector.iter().map(|x| num(*x)));
            row.push(num(iter.scale));
            t.row(row);
        }
        s.push_str(&t.render("  "));
        let _ = writeln!(
            s,
            "  {} after {} iterates: eigenvalue {}, shape [{}]",
            if it.converged {
                "converged"
            } else {
                "NOT converged"
            },
            it.iterates.len(),
            num(it.eigenvalue),
            it.shape
                .iter()
                .map(|x| num(*x))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if let Some(h) = &m.holzer {
        let roots: Vec<String> = h.roots.iter().map(|x| num(*x)).collect();
        let _ = writeln!(s, "  roots of the residual (rad/s): {}", roots.join(", "));
        for (root, table) in h.roots.iter().zip(&h.tables) {
            if *root == 0.0 {
                continue;
            }
            let _ = writeln!(s, "  station table at w = {} rad/s:", num(*root));
            let mut t = Table::new(vec![vec![
                "station".into(),
                "J".into(),
                "theta".into(),
                "w^2 J theta".into(),
                "torque".into(),
                "k".into(),
            ]]);
            for row in table {
                t.row(vec![
                    format!("{}", row.station),
                    num(row.inertia),
                    num(row.angle),
                    num(row.inertia_torque),
                    num(row.torque),
                    row.stiffness.map_or("-".into(), num),
                ]);
            }
            s.push_str(&t.render("  "));
        }
    }
    let _ = writeln!(
        s,
        "  estimate of mode {}: {}; exact {}; error {} %",
        m.mode,
        q(m.estimate, w),
        q(m.exact, w),
        num(100.0 * (m.estimate - m.exact) / m.exact)
    );
}

fn matrix(s: &mut String, name: char, labels: &[String], kinds: &[CoordKind], m: &faer::Mat<f64>) {
    let mut header = vec![format!("{name}")];
    header.extend(labels.iter().cloned());
    let mut t = Table::new(vec![header]);
    for i in 0..labels.len() {
        let mut row = vec![labels[i].clone()];
        for j in 0..labels.len() {
            let v = m[(i, j)];
            row.push(if v == 0.0 { "0".into() } else { num(v) });
        }
        t.row(row);
    }
    s.push_str(&t.render("  "));
    // Units per entry kind, stated once.
    let mut units: Vec<String> = Vec::new();
    for a in [CoordKind::Translation, CoordKind::Rotation] {
        for b in [CoordKind::Translation, CoordKind::Rotation] {
            if kinds.contains(&a)
                && kinds.contains(&b)
                && !(a == CoordKind::Rotation && b == CoordKind::Translation)
            {
                units.push(format!(
                    "{}-{}: {}",
                    short(a),
                    short(b),
                    unit_string(entry_dim(name, a, b))
                ));
            }
        }
    }
    let _ = writeln!(s, "  units: {}", units.join(", "));
}

fn short(k: CoordKind) -> &'static str {
    match k {
        CoordKind::Translation => "translation",
        CoordKind::Rotation => "rotation",
    }
}

fn matrices(s: &mut String, r: &MatricesResult) {
    matrix(s, 'M', &r.coordinates, &r.kinds, &r.m);
    matrix(s, 'C', &r.coordinates, &r.kinds, &r.c);
    matrix(s, 'K', &r.coordinates, &r.kinds, &r.k);
    if let Some(kl) = &r.k_loss {
        let _ = writeln!(s, "  hysteretic part (imaginary stiffness):");
        matrix(s, 'K', &r.coordinates, &r.kinds, kl);
    }
    if let Some((full, reduced, t)) = &r.t {
        let _ = writeln!(s, "  T (q_full = T q):");
        let mut header = vec!["T".to_string()];
        header.extend(reduced.iter().cloned());
        let mut tab = Table::new(vec![header]);
        for (i, f) in full.iter().enumerate() {
            let mut row = vec![f.clone()];
            for j in 0..reduced.len() {
                let v = t[(i, j)];
                row.push(if v == 0.0 { "0".into() } else { num(v) });
            }
            tab.row(row);
        }
        s.push_str(&tab.render("  "));
    }
    for n in &r.notes {
        let _ = writeln!(s, "  note: {n}");
    }
}

fn statics(s: &mut String, r: &StaticResult) {
    if let Some(g) = r.gravity {
        let _ = writeln!(
            s,
            "  gravity g = {} (linearized about the equilibrium)",
            q(g, Dim::new(0, 1, -2, 0))
        );
    }
    if !r.loads_used.is_empty() {
        let _ = writeln!(s, "  static loads: {}", r.loads_used.join(", "));
    }
    if !r.loads_skipped.is_empty() {
        let _ = writeln!(
            s,
            "  skipped (no static part): {}",
            r.loads_skipped.join(", ")
        );
    }
    let mut t = Table::new(vec![vec!["coordinate".into(), "displacement".into()]]);
    for (i, c) in r.coordinates.iter().enumerate() {
        t.row(vec![c.clone(), q(r.displacement[i], r.kinds[i].dim())]);
    }
    s.push_str(&t.render("  "));
    if !r.forces.is_empty() {
        let mut t = Table::new(vec![vec!["spring".into(), "force (tension +)".into()]]);
        for (n, f, k) in &r.forces {
            let d = if *k == CoordKind::Rotation {
                Dim::new(1, 2, -2, 0)
            } else {
                Dim::FORCE
            };
            t.row(vec![n.clone(), q(*f, d)]);
        }
        s.push_str(&t.render("  "));
    }
}

fn contribution_line(c: &Contribution, total_dim: Dim) -> String {
    let value = match &c.derivation {
        Some(d) => format!("({d})"),
        None => q(c.value, c.value_dim),
    };
    if (c.factor - 1.0).abs() < 1e-12 && c.factor_dim.is_none() {
        return match &c.derivation {
            Some(_) => format!("{}: {value} = {}", c.element, q(c.total, total_dim)),
            None => format!("{}: {value}", c.element),
        };
    }
    let body = if c.factor_dim.is_none() {
        format!("{}: {} * ({})^2", c.element, value, num(c.factor))
    } else {
        format!(
            "{}: {} * ({})^2",
            c.element,
            value,
            q(c.factor, c.factor_dim)
        )
    };
    format!("{body} = {}", q(c.total, total_dim))
}

fn equivalent(s: &mut String, r: &EquivalentResult) {
    let (md, kd, cd) = r.dims();
    let (mn, kn, cn) = match r.kind {
        CoordKind::Translation => ("m_eq", "k_eq", "c_eq"),
        CoordKind::Rotation => ("I_eq", "k_t,eq", "c_t,eq"),
    };
    let _ = writeln!(s, "  coordinate {} ({})", r.coordinate, r.kind.word());
    let section = |s: &mut String, name: &str, total: f64, dim: Dim, terms: &[Contribution]| {
        let _ = writeln!(s, "  {name} = {}", q(total, dim));
        for c in terms.iter().filter(|c| c.total != 0.0) {
            let _ = writeln!(s, "    {}", contribution_line(c, dim));
        }
    };
    section(s, mn, r.mass, md, &r.mass_terms);
    section(s, kn, r.stiffness, kd, &r.stiffness_terms);
    if r.damping != 0.0 {
        section(s, cn, r.damping, cd, &r.damping_terms);
    }
    if !r.condensed.is_empty() {
        let _ = writeln!(
            s,
            "  (through the condensed coordinates {}: the totals combine them in series)",
            r.condensed.join(", ")
        );
    }
    let _ = writeln!(
        s,
        "  w_n = sqrt({kn}/{mn}) = {} = {}, period {}",
        q(r.omega, Dim::new(0, 0, -1, 1)),
        q(r.omega / (2.0 * std::f64::consts::PI), HZ),
        if r.omega > 0.0 {
            q(2.0 * std::f64::consts::PI / r.omega, Dim::TIME)
        } else {
            "inf".into()
        }
    );
    if r.damping != 0.0 {
        let _ = writeln!(s, "  zeta = {cn} / (2 sqrt({kn} {mn})) = {}", num(r.zeta));
        if r.zeta < 1.0 {
            let _ = writeln!(
                s,
                "  w_d = w_n sqrt(1 - zeta^2) = {}",
                q(
                    r.omega * (1.0 - r.zeta * r.zeta).sqrt(),
                    Dim::new(0, 0, -1, 1)
                )
            );
        } else {
            let _ = writeln!(s, "  overdamped (zeta >= 1): no oscillation");
        }
    }
    if let Some(d) = r.static_deflection {
        let _ = writeln!(
            s,
            "  static deflection under gravity (g = {}) = {}",
            q(r.g, Dim::new(0, 1, -2, 0)),
            q(d, r.kind.dim())
        );
    }
}

fn harmonic(s: &mut String, r: &HarmonicResult) {
    if let Some(route) = &r.route {
        let _ = writeln!(s, "  {route}");
    }
    if r.own_frequency {
        let _ = writeln!(
            s,
            "  every input is at this one frequency (no `frequency` given)"
        );
    }
    let _ = writeln!(
        s,
        "  at w = {} ({})",
        q(r.omega, Dim::new(0, 0, -1, 1)),
        q(r.omega / (2.0 * std::f64::consts::PI), HZ)
    );
    if !r.inputs.is_empty() {
        let _ = writeln!(s, "  inputs evaluated at w: {}", r.inputs.join(", "));
    }
    if !r.skipped.is_empty() {
        let _ = writeln!(
            s,
            "  skipped (not frequency-domain): {}",
            r.skipped.join(", ")
        );
    }
    let one = r.one_dof.is_some();
    let mut t = Table::new(vec![vec![
        "coordinate".into(),
        "amplitude".into(),
        if one {
            "phase lag (0..180)".into()
        } else {
            "phase lag".into()
        },
        "in phase".into(),
        "quadrature".into(),
    ]]);
    let largest = r.largest();
    for (i, c) in r.coordinates.iter().enumerate() {
        let d = r.kinds[i].dim();
        let amp = r.amplitude(i);
        let (a, p) = if amp <= 1e-9 * largest {
            ("0".to_string(), "-".to_string())
        } else {
            (
                q(amp, d),
                r.lag_deg_within(i, largest)
                    .map_or("-".into(), |x| format!("{} deg", num(x))),
            )
        };
        let clean = |v: f64| {
            if v.abs() <= 1e-9 * largest {
                "0".to_string()
            } else {
                q(v, d)
            }
        };
        t.row(vec![c.clone(), a, p, clean(r.x[i].0), clean(r.x[i].1)]);
    }
    s.push_str(&t.render("  "));
    let _ = writeln!(s, "  x(t) = amplitude sin(w t - lag); in phase and quadrature are the sin(w t) and cos(w t) parts");
    if let Some(name) = &r.reversed_input {
        let _ = writeln!(
            s,
            "  `{name}` drives the coordinate in its negative direction: the lag is measured from that generalized force, -{name}(t)"
        );
    }
    for f in &r.friction {
        let _ = writeln!(
            s,
            "  friction {}: equivalent viscous damping c_eq = 4 F / (pi w X) = {} (force ratio F/F0 = {}, valid below pi/4 = 0.7854){}",
            f.element,
            if f.c_eq.is_finite() { q(f.c_eq, Dim::new(1, 0, -1, 0)) } else { "-".into() },
            num(f.ratio),
            if f.converged { "" } else { "; NOT converged" }
        );
    }
    if let Some(o) = &r.one_dof {
        let _ = writeln!(
            s,
            "  w_n = {}, zeta = {}, r = w/w_n = {}",
            q(o.omega_n, Dim::new(0, 0, -1, 1)),
            num(o.zeta),
            num(o.r)
        );
        let _ = writeln!(
            s,
            "  magnification M(r, zeta) = X k / F = {}",
            num(o.magnification)
        );
        if let Some((name, v)) = &o.ratio {
            let _ = writeln!(s, "  {name} = {}", num(*v));
        }
        let fd = if r.kinds.first() == Some(&CoordKind::Rotation) {
            Dim::new(1, 2, -2, 0)
        } else {
            Dim::FORCE
        };
        let _ = writeln!(
            s,
            "  force transmitted to ground and supports: {}",
            q(o.transmitted_force, fd)
        );
    }
    if !r.times.is_empty() {
        let mut header = vec!["t".to_string()];
        header.extend(r.coordinates.iter().cloned());
        let mut t = Table::new(vec![header]);
        for &time in &r.times {
            let mut row = vec![q(time, Dim::TIME)];
            for (i, (a, b)) in r.x.iter().enumerate() {
                let v = a * (r.omega * time).sin() + b * (r.omega * time).cos();
                row.push(q(v, r.kinds[i].dim()));
            }
            t.row(row);
        }
        let _ = writeln!(s, "  steady state at the requested times:");
        s.push_str(&t.render("  "));
    }
}

fn frf(s: &mut String, r: &crate::analysis::frequency::frf::FrfResult) {
    let _ = writeln!(
        s,
        "  {} of {} per unit {}",
        r.quantity.word(),
        r.output,
        r.input
    );
    let _ = writeln!(s, "  {}; {} frequencies ({} requested, {} spacing, plus points clustered at each natural frequency)",
        r.method, r.omegas.len(), r.user_points, if r.spacing_log { "log" } else { "linear" });
    if !r.natural.is_empty() {
        let w: Vec<String> = r.natural.iter().map(|w| num(*w)).collect();
        let _ = writeln!(
            s,
            "  natural frequencies in range (rad/s): {}",
            w.join(", ")
        );
    }
    if r.peaks.is_empty() {
        let _ = writeln!(s, "  no peak in range");
    } else {
        let unit = unit_string(r.h_dim);
        let mut t = Table::new(vec![
            vec![
                "peak".into(),
                "w".into(),
                "|H|".into(),
                "half-power w1, w2".into(),
                "zeta ~ (w2-w1)/2w".into(),
            ],
            vec!["".into(), "rad/s".into(), unit, "rad/s".into(), "".into()],
        ]);
        for (i, p) in r.peaks.iter().enumerate() {
            t.row(vec![
                format!("{}", i + 1),
                num(p.omega),
                if p.unbounded {
                    "unbounded (undamped)".into()
                } else {
                    num(p.magnitude)
                },
                p.half_power
                    .map_or("-".into(), |(a, b)| format!("{}, {}", num(a), num(b))),
                p.zeta.map_or("-".into(), num),
            ]);
        }
        s.push_str(&t.render("  "));
    }
    let _ = writeln!(s, "  the full table and plot: `vib run --out DIR`");
}

fn superposed(s: &mut String, r: &crate::analysis::frequency::superposition::SuperposedResult) {
    let _ = writeln!(
        s,
        "  each input at its own frequency, superposed: {}",
        r.inputs.join(", ")
    );
    if !r.skipped.is_empty() {
        let _ = writeln!(
            s,
            "  skipped (not frequency-domain): {}",
            r.skipped.join(", ")
        );
    }
    for f in &r.fourier {
        let _ = writeln!(s, "  Fourier series of {} (period {}, w0 = {}): F = a0/2 + sum a_i cos(i w0 t) + b_i sin(i w0 t) = a0/2 + sum c_i sin(i w0 t + kappa_i)",
            f.input, q(f.period, Dim::TIME), q(f.omega0(), Dim::new(0, 0, -1, 1)));
        let _ = writeln!(s, "  a0/2 = {}", q(f.a0 / 2.0, f.dim));
        let u = unit_string(f.dim);
        let mut t = Table::new(vec![
            vec![
                "i".into(),
                "w_i".into(),
                "a_i".into(),
                "b_i".into(),
                "c_i".into(),
                "kappa_i".into(),
            ],
            vec![
                "".into(),
                "rad/s".into(),
                u.clone(),
                u.clone(),
                u,
                "deg".into(),
            ],
        ]);
        for i in 0..f.a.len() {
            let (c, k) = f.c(i);
            let clean = |v: f64| {
                if v.abs() <= 1e-9 * c.max(f.a0.abs()).max(1e-300) * 1e3 {
                    "0".to_string()
                } else {
                    num(v)
                }
            };
            t.row(vec![
                format!("{}", i + 1),
                num(f.omega0() * (i + 1) as f64),
                clean(f.a[i]),
                clean(f.b[i]),
                clean(c),
                if c > 0.0 {
                    num(k.to_degrees())
                } else {
                    "-".into()
                },
            ]);
        }
        s.push_str(&t.render("  "));
    }
    let mut header = vec!["component".to_string(), "w (rad/s)".to_string()];
    let one = r.components.first().is_some_and(|c| c.r.is_some());
    if one {
        header.push("r".into());
        header.push("M".into());
    }
    for c in &r.coordinates {
        header.push(format!("{c} amplitude"));
        header.push("lag (deg)".into());
    }
    let mut t = Table::new(vec![header]);
    for (k, c) in r.components.iter().enumerate() {
        let mut row = vec![
            format!("{} ({})", k + 1, c.sources.join(", ")),
            num(c.omega),
        ];
        if one {
            row.push(c.r.map_or("-".into(), num));
            row.push(c.magnification.map_or("-".into(), num));
        }
        for (i, (re, im)) in c.x.iter().enumerate() {
            row.push(q(re.hypot(*im), r.kinds[i].dim()));
            row.push(num((-im.atan2(*re)).to_degrees()));
        }
        t.row(row);
    }
    s.push_str(&t.render("  "));
    if let Some(sx) = &r.static_x {
        let parts: Vec<String> = r
            .coordinates
            .iter()
            .zip(sx)
            .map(|(c, x)| format!("{c} = {}", q(*x, Dim::LENGTH)))
            .collect();
        let _ = writeln!(s, "  static part (mean load): {}", parts.join(", "));
    }
    let mut t = Table::new(vec![vec![
        "coordinate".into(),
        "bound (sum)".into(),
        "peak of the sum".into(),
        "acceleration bound".into(),
        "acceleration peak".into(),
    ]]);
    for (i, c) in r.coordinates.iter().enumerate() {
        let d = r.kinds[i].dim();
        let ad = d.div(Dim::TIME).div(Dim::TIME);
        t.row(vec![
            c.clone(),
            q(r.bound[0][i], d),
            r.peak[0]
                .as_ref()
                .map_or("(not periodic)".into(), |p| q(p[i], d)),
            q(r.bound[2][i], ad),
            r.peak[2].as_ref().map_or("-".into(), |p| q(p[i], ad)),
        ]);
    }
    s.push_str(&t.render("  "));
    match r.period {
        Some(tp) => {
            let _ = writeln!(
                s,
                "  the components share the period {}: the peak is the maximum of |x(t)| over it",
                q(tp, Dim::TIME)
            );
        }
        None => {
            let _ = writeln!(s, "  the frequencies are not commensurate: the sum never repeats, so the bound is the answer (stated as a bound)");
        }
    }
    if let Some(b) = r.transmitted_bound {
        // A torsional model transmits a moment (N*m), as its JSON says.
        let fd = if r.kinds.first() == Some(&CoordKind::Rotation) {
            Dim::new(1, 2, -2, 0)
        } else {
            Dim::FORCE
        };
        let _ = writeln!(
            s,
            "  transmitted force: bound {}{}",
            q(b, fd),
            r.transmitted_peak
                .map_or(String::new(), |p| format!(", peak {}", q(p, fd)))
        );
    }
    if !r.times.is_empty() {
        let mut header = vec!["t".to_string()];
        header.extend(r.coordinates.iter().cloned());
        let mut t = Table::new(vec![header]);
        for &time in &r.times {
            let mut row = vec![q(time, Dim::TIME)];
            for i in 0..r.coordinates.len() {
                row.push(q(r.at(i, time), r.kinds[i].dim()));
            }
            t.row(row);
        }
        let _ = writeln!(s, "  steady state at the requested times:");
        s.push_str(&t.render("  "));
    }
}

fn transient(s: &mut String, r: &crate::analysis::time::transient::TransientResult) {
    use crate::analysis::time::transient::Method;
    if let Some(fd) = &r.friction_decay {
        let d = r.kinds.first().map_or(Dim::LENGTH, |k| k.dim());
        let _ = writeln!(
            s,
            "  Coulomb friction free decay (closed form): motion about +-Delta, Delta = F/k = {}",
            q(fd.delta, d)
        );
        let _ = writeln!(s, "  the amplitude drops 2 Delta = {} each half cycle ({} per cycle); half period pi/w_n = {}",
            q(2.0 * fd.delta, d), q(4.0 * fd.delta, d), q(fd.half_period, Dim::TIME));
        let mut t = Table::new(vec![vec![
            "half cycle".into(),
            "ends at t".into(),
            "turning point".into(),
        ]]);
        for (i, x) in fd.turning_points.iter().enumerate() {
            t.row(vec![
                format!("{i}"),
                q(i as f64 * fd.half_period, Dim::TIME),
                q(*x, d),
            ]);
        }
        s.push_str(&t.render("  "));
        let _ = writeln!(s, "  stops after {} half cycles at t = {}, at rest at {} (the spring cannot overcome static friction)",
            fd.turning_points.len() - 1, q(fd.stop_time, Dim::TIME), q(fd.rest, d));
        for n in &r.notes {
            let _ = writeln!(s, "  {n}");
        }
        return;
    }
    let method = match r.method {
        Method::Exact => format!(
            "exact discretization, input {} between steps",
            match r.hold {
                crate::analysis::time::transient::Hold::Linear => "linear",
                crate::analysis::time::transient::Hold::Constant => "held constant",
                crate::analysis::time::transient::Hold::Midpoint => "taken at mid-step",
            }
        ),
        Method::Newmark => "Newmark average acceleration (gamma = 1/2, beta = 1/4)".into(),
        Method::Rk4 => "classical Runge-Kutta (rk4)".into(),
        Method::Euler => "explicit (forward) Euler".into(),
        Method::Trapezoid => "trapezoidal rule on the convolution integral".into(),
        Method::Adaptive => "adaptive Runge-Kutta (Dormand-Prince 5(4)) with event location".into(),
    };
    // An adaptive run chooses its own steps: the grid is where it is sampled.
    let (step_word, steps_word) = if r.method == Method::Adaptive {
        ("sampled every", "samples")
    } else {
        ("step", "steps")
    };
    let _ = writeln!(
        s,
        "  {method}; {step_word} {}, {} {steps_word} to {}",
        q(r.step, Dim::TIME),
        r.steps,
        q(r.until, Dim::TIME)
    );
    let _ = writeln!(s, "  step set by: {}", r.step_reason);
    match r.self_check {
        Some(crate::analysis::time::transient::SelfCheck::HalfStep {
            half,
            difference: d,
        }) => {
            let _ = writeln!(
                s,
                "  self-check: the run at half the step ({}) differs by {} of the largest displacement or velocity ({} the {:e} limit)",
                q(half, Dim::TIME),
                if d.is_finite() { format!("{d:.1e}") } else { "an unbounded amount".into() },
                if d <= crate::analysis::time::transient::CHECK_TOL { "within" } else { "beyond" },
                crate::analysis::time::transient::CHECK_TOL
            );
        }
        Some(crate::analysis::time::transient::SelfCheck::Tighter {
            rtol,
            difference: d,
        }) => {
            let _ = writeln!(
                s,
                "  self-check: the run at relative tolerance {rtol:e} differs by {} of the largest displacement or velocity ({} the {:e} limit)",
                if d.is_finite() { format!("{d:.1e}") } else { "an unbounded amount".into() },
                if d <= crate::analysis::time::transient::CHECK_TOL { "within" } else { "beyond" },
                crate::analysis::time::transient::CHECK_TOL
            );
        }
        Some(crate::analysis::time::transient::SelfCheck::Exact { bound }) => {
            let _ = writeln!(
                s,
                "  self-check: exact at every step (each input is carried exactly by the step); peaks between steps interpolated to within {bound:.1e} of their size"
            );
        }
        None => {}
    }
    if !r.inputs.is_empty() {
        let _ = writeln!(s, "  inputs: {}", r.inputs.join(", "));
    }
    for n in &r.notes {
        let _ = writeln!(s, "  {n}");
    }
    if let Some(f) = &r.free {
        let _ = writeln!(s, "  free response: {}", f.formula());
        let _ = writeln!(
            s,
            "  w_n = {}, zeta = {}",
            q(f.omega_n, Dim::new(0, 0, -1, 1)),
            num(f.zeta)
        );
        if let Some(d) = f.log_decrement() {
            let _ = writeln!(s, "  logarithmic decrement 2 pi zeta / sqrt(1 - zeta^2) = {}; {} cycles to decay to 1 %", num(d), num(100f64.ln() / d));
        }
    }
    let mut t = Table::new(vec![vec![
        "coordinate".into(),
        "peak |x|".into(),
        "at t".into(),
    ]]);
    for (i, c) in r.coordinates.iter().enumerate() {
        t.row(vec![
            c.clone(),
            q(r.peak[i], r.kinds[i].dim()),
            q(r.peak_time[i], Dim::TIME),
        ]);
    }
    s.push_str(&t.render("  "));
    if let Some((p, formula)) = &r.closed_form {
        let d = r.kinds.first().map_or(Dim::LENGTH, |k| k.dim());
        let _ = writeln!(
            s,
            "  closed form (convolution integral), {formula}: peak {} beside the numerical {}",
            q(*p, d),
            q(r.peak[0], d)
        );
    }
    if !r.samples.is_empty() {
        let mut header = vec!["t".to_string()];
        for c in &r.coordinates {
            header.push(c.to_string());
            header.push(format!("{c}'"));
        }
        let mut t = Table::new(vec![header]);
        for smp in &r.samples {
            let mut row = vec![q(smp.t, Dim::TIME)];
            for i in 0..r.coordinates.len() {
                let d = r.kinds[i].dim();
                row.push(q(smp.x[i], d));
                row.push(q(smp.v[i], d.div(Dim::TIME)));
            }
            t.row(row);
        }
        let _ = writeln!(s, "  state at the requested times:");
        s.push_str(&t.render("  "));
    }
    if let Some(tr) = &r.trace {
        let mut header = vec!["step".to_string(), "t".to_string()];
        for c in &r.coordinates {
            header.push(c.to_string());
            header.push(format!("{c}'"));
            header.push(format!("{c}''"));
        }
        let mut t = Table::new(vec![header]);
        for (i, smp) in tr.iter().enumerate() {
            let mut row = vec![format!("{i}"), num(smp.t)];
            for j in 0..r.coordinates.len() {
                row.push(format_sig(smp.x[j], 6));
                row.push(format_sig(smp.v[j], 6));
                row.push(format_sig(smp.a[j], 6));
            }
            t.row(row);
        }
        let _ = writeln!(s, "  trace (SI units, 6 significant figures):");
        s.push_str(&t.render("  "));
    }
    if !r.force_peaks.is_empty() {
        let mut t = Table::new(vec![vec![
            "element".into(),
            "peak |force|".into(),
            "at t".into(),
        ]]);
        for (name, kind, f, time) in &r.force_peaks {
            let d = if *kind == CoordKind::Rotation {
                Dim::new(1, 2, -2, 0)
            } else {
                Dim::FORCE
            };
            t.row(vec![name.clone(), q(*f, d), q(*time, Dim::TIME)]);
        }
        s.push_str(&t.render("  "));
    }
    if let Some((f, time)) = r.transmitted_peak {
        // A torsional model transmits a moment (N*m), as its JSON says.
        let fd = if r.kinds.first() == Some(&CoordKind::Rotation) {
            Dim::new(1, 2, -2, 0)
        } else {
            Dim::FORCE
        };
        let _ = writeln!(
            s,
            "  peak force into ground and supports: {} at t = {}",
            q(f, fd),
            q(time, Dim::TIME)
        );
    }
    if let Some(e) = r.energy_drift {
        let _ = writeln!(
            s,
            "  energy drift of this undamped, unforced run: {}",
            format_sig(e, 2)
        );
    }
}

fn flexibility(s: &mut String, r: &crate::analysis::structure::flexibility::FlexibilityResult) {
    match &r.a {
        Some(a) => {
            let _ = writeln!(
                s,
                "  flexibility A = K^-1 (column j: displacements under a unit load at j):"
            );
            matrix_plain(s, "A", &r.coordinates, a);
            if let Some(d) = &r.dynamic_matrix {
                let _ = writeln!(s, "  dynamic matrix A M:");
                matrix_plain(s, "AM", &r.coordinates, d);
            }
        }
        None => {
            let parts: Vec<String> = r
                .rigid_mode
                .as_ref()
                .map(|m| {
                    r.coordinates
                        .iter()
                        .zip(m)
                        .filter(|(_, x)| x.abs() > 1e-9)
                        .map(|(c, x)| format!("{c} = {}", num(*x)))
                        .collect()
                })
                .unwrap_or_default();
            let _ = writeln!(
                s,
                "  K is singular: no flexibility matrix exists (rigid-body mode {})",
                parts.join(", ")
            );
        }
    }
    let _ = writeln!(
        s,
        "  det K = {} (SI units of the coordinates)",
        format_sig(r.det_k, 6)
    );
    if let Some(p) = &r.polynomial {
        let n = p.len() - 1;
        let terms: Vec<String> = p
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let pw = n - i;
                match pw {
                    0 => num(*c),
                    1 => format!("{} w^2", num(*c)),
                    _ => format!("{} w^{}", num(*c), 2 * pw),
                }
            })
            .collect();
        let _ = writeln!(
            s,
            "  characteristic polynomial det(K - w^2 M) = {} = 0",
            terms.join(" + ").replace("+ -", "- ")
        );
    }
    let _ = writeln!(s, "  orthogonality of the mass-normalized modes: phi_i^T M phi_j (identity) and phi_i^T K phi_j (diag w_i^2):");
    let labels: Vec<String> = (1..=r.mass_products.nrows())
        .map(|i| format!("{i}"))
        .collect();
    matrix_plain(s, "M", &labels, &r.mass_products);
    matrix_plain(s, "K", &labels, &r.stiffness_products);
}

fn matrix_plain(s: &mut String, name: &str, labels: &[String], m: &faer::Mat<f64>) {
    let mut header = vec![name.to_string()];
    header.extend(labels.iter().cloned());
    let mut t = Table::new(vec![header]);
    let big = (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
        .fold(0.0f64, |a, (i, j)| a.max(m[(i, j)].abs()));
    for i in 0..labels.len() {
        let mut row = vec![labels[i].clone()];
        for j in 0..labels.len() {
            let v = m[(i, j)];
            row.push(if v.abs() <= 1e-12 * big {
                "0".into()
            } else {
                num(v)
            });
        }
        t.row(row);
    }
    s.push_str(&t.render("  "));
}

fn spectrum(s: &mut String, r: &crate::analysis::time::spectrum::SpectrumResult) {
    let _ = writeln!(s, "  response spectrum of {} (duration t0 = {}, peak F0 = {}): peak over all time, residual phase included",
        r.pulse, q(r.duration, Dim::TIME), q(r.peak_force, Dim::FORCE));
    for (label, data) in [
        ("displacement k x_max / F0", &r.displacement),
        ("transmitted force max |k x + c x'| / F0", &r.force),
    ] {
        let _ = writeln!(s, "  {label}:");
        let mut header = vec!["t0/Tn".to_string()];
        header.extend(r.zetas.iter().map(|z| format!("zeta = {}", num(*z))));
        let mut t = Table::new(vec![header]);
        let stride = (r.ratios.len() / 20).max(1);
        for (i, ratio) in r.ratios.iter().enumerate() {
            if i % stride != 0 && i + 1 != r.ratios.len() {
                continue;
            }
            let mut row = vec![num(*ratio)];
            row.extend(data.iter().map(|d| num(d[i])));
            t.row(row);
        }
        s.push_str(&t.render("  "));
    }
    if let Some((ratio, z, sd, xmax, sf, fmax)) = r.model {
        let _ = writeln!(s, "  this model: t0/Tn = {}, zeta = {}: k x_max/F0 = {}, x_max = {}; F_T,max/F0 = {}, F_T,max = {}",
            num(ratio), num(z), num(sd), q(xmax, Dim::LENGTH), num(sf), q(fmax, Dim::FORCE));
    }
}

fn design(s: &mut String, r: &crate::analysis::study::design::DesignResult) {
    use crate::analysis::study::design::Goal;
    let ps = &r.parameters;
    // `k = 5.2e5 N/m, c = 120 N*s/m`
    let point = |xs: &[f64]| {
        ps.iter()
            .zip(xs)
            .map(|(p, x)| format!("{} = {}", p.name, q(*x, p.dim)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let [p] = ps.as_slice() {
        let _ = writeln!(
            s,
            "  vary {} from {} to {} ({} points, {}; goal {})",
            p.name,
            q(p.from, p.dim),
            q(p.to, p.dim),
            r.points,
            if r.log { "log-spaced" } else { "evenly spaced" },
            r.goal.word()
        );
    } else {
        for p in ps {
            let _ = writeln!(
                s,
                "  vary {} from {} to {}",
                p.name,
                q(p.from, p.dim),
                q(p.to, p.dim)
            );
        }
        let _ = writeln!(
            s,
            "  {} points per parameter; goal {}",
            r.points,
            r.goal.word()
        );
    }
    for c in &r.requirements {
        let _ = writeln!(s, "  require {c}");
    }
    let bound = |b: bool| if b { " (range bound)" } else { "" };
    match r.goal {
        Goal::Solve => {
            if r.solutions.is_empty() {
                let _ = writeln!(s, "  no solution at resolution {}", r.resolution);
            }
            for (j, x) in r.solutions.iter().enumerate() {
                let _ = writeln!(s, "  solution {}: {}", j + 1, point(x));
            }
        }
        _ if ps.len() == 1 => {
            let p = &ps[0];
            if r.intervals.is_empty() {
                let _ = writeln!(s, "  no admissible value at resolution {}", r.resolution);
            }
            for iv in &r.intervals {
                let _ = writeln!(
                    s,
                    "  admissible: {} from {}{} to {}{}",
                    p.name,
                    q(iv.lower, p.dim),
                    bound(iv.lower_bound),
                    q(iv.upper, p.dim),
                    bound(iv.upper_bound)
                );
            }
        }
        _ => {
            if r.value.is_none() {
                let _ = writeln!(s, "  no admissible value at resolution {}", r.resolution);
            }
        }
    }
    if let Some(v) = &r.value {
        let what = match (r.goal, ps.len()) {
            (Goal::Minimize, 1) => "the smallest admissible value".to_string(),
            (Goal::Maximize, 1) => "the largest admissible value".to_string(),
            (Goal::Minimize, _) => format!(
                "the smallest admissible {}, with the best {} there",
                ps[0].name, ps[1].name
            ),
            (Goal::Maximize, _) => format!(
                "the largest admissible {}, with the best {} there",
                ps[0].name, ps[1].name
            ),
            _ => "the first solution".to_string(),
        };
        let _ = writeln!(s, "  design: {} ({what})", point(v));
    }
    if let (Some(at), false) = (&r.verified_at, r.verification.is_empty()) {
        let _ = writeln!(s, "  verified by a run at {}:", point(at));
        for c in &r.verification {
            let at = match &c.worst_at {
                Some((n, w)) => format!(" (worst at {n} = {})", format_quantity(*w)),
                None => String::new(),
            };
            let _ = writeln!(
                s,
                "    {} {}: {} {} {}{at}",
                if c.holds { "holds" } else { "FAILS" },
                c.text.split(' ').next().unwrap_or(""),
                q(c.lhs, c.dim),
                c.compare.symbol(),
                q(c.rhs, c.dim),
            );
        }
    }
    for (text, v) in &r.shown {
        let v = match v {
            Ok((x, d)) => q(*x, *d),
            Err(why) => format!("failed ({why})"),
        };
        let _ = writeln!(s, "  show {text} = {v}");
    }
    let _ = writeln!(
        s,
        "  resolution: {}; an admissible {} narrower than that may be missed",
        r.resolution,
        if ps.len() == 1 { "interval" } else { "region" }
    );
    let failures = if r.failures.is_empty() {
        String::new()
    } else {
        format!(
            "; failed trials: {}",
            r.failures
                .iter()
                .map(|(c, n)| format!("{n} x {c}"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let _ = writeln!(s, "  {} trial runs{failures}", r.trials);
}

fn convergence(s: &mut String, r: &ConvergenceResult) {
    let mass = if r.lumped { "lumped" } else { "consistent" };
    let _ = writeln!(
        s,
        "  finite elements ({mass} mass) at {} meshes beside the exact frequencies; error = (FE - exact)/exact, order = ln(e_prev/e)/ln(N/N_prev)",
        r.elements.len()
    );
    if let Some(route) = &r.exact_route {
        let _ = writeln!(s, "  {route}");
    }
    if r.rigid > 0 {
        let _ = writeln!(
            s,
            "  {} rigid-body mode{} (0 Hz in both) left out: mode 1 is the first elastic one",
            r.rigid,
            if r.rigid == 1 { "" } else { "s" }
        );
    }
    let hz = |w: f64| q(w / (2.0 * std::f64::consts::PI), HZ);
    for (i, &we) in r.exact.iter().enumerate() {
        let _ = writeln!(s, "  mode {} (exact {})", i + 1, hz(we));
        let mut t = Table::new(vec![vec![
            "elements".into(),
            "coordinates".into(),
            "frequency".into(),
            "error".into(),
            "order".into(),
        ]]);
        for (j, n) in r.elements.iter().enumerate() {
            let dash = || "-".to_string();
            t.row(vec![
                n.to_string(),
                r.coordinates[j].to_string(),
                r.fe[i][j].map_or_else(dash, hz),
                r.error[i][j].map_or_else(dash, |e| format!("{e:.2e}")),
                r.order[i][j].map_or_else(dash, |p| format!("{p:.2}")),
            ]);
        }
        s.push_str(&t.render("    "));
    }
    // The finest mesh's route says what the elements are and how its modes were found;
    // a coarser one only where it took another route than the dense solver.
    let last = r.routes.len().saturating_sub(1);
    for (j, (n, route)) in r.elements.iter().zip(&r.routes).enumerate() {
        let Some(route) = route else { continue };
        if j == last || route.contains("LOBPCG") || route.contains("Lanczos") {
            let _ = writeln!(s, "  {n} per member: {route}");
        }
    }
}

fn sweep(s: &mut String, r: &crate::analysis::study::sweep::SweepResult) {
    let p = &r.parameter;
    let mut header = vec![format!("{} [{}]", p.name, crate::units::unit_string(p.dim))];
    header.extend(r.items.iter().cloned());
    let mut t = Table::new(vec![header]);
    for (x, row) in r.values.iter().zip(&r.rows) {
        let mut cells = vec![num(*x)];
        cells.extend(row.iter().map(|v| match v {
            Ok((x, d)) => q(*x, *d),
            Err(why) => format!("failed ({why})"),
        }));
        t.row(cells);
    }
    s.push_str(&t.render("  "));
}
