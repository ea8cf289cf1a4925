//! The text of the nonlinear analyses' results: `equilibria` and `period`.

use super::table::Table;
use crate::analysis::nonlinear::equilibria::EquilibriaResult;
use crate::analysis::nonlinear::harmonic_balance::{HarmonicBalanceResult, Stability};
use crate::analysis::nonlinear::limit_cycle::LimitCycleResult;
use crate::analysis::nonlinear::period::PeriodResult;
use crate::units::{format_quantity, format_sig, Dim, Quantity};
use std::f64::consts::TAU;
use std::fmt::Write;

fn q(v: f64, d: Dim) -> String {
    format_quantity(Quantity::new(v, d))
}

/// An eigenvalue as `a + b i` in 1/s.
fn complex(re: f64, im: f64) -> String {
    match (re == 0.0, im == 0.0) {
        (_, true) => format_sig(re, 4),
        (true, false) => format!("{}i", format_sig(im, 4)),
        _ => format!(
            "{} {} {}i",
            format_sig(re, 4),
            if im < 0.0 { "-" } else { "+" },
            format_sig(im.abs(), 4)
        ),
    }
}

pub(super) fn equilibria(s: &mut String, r: &EquilibriaResult) {
    let range: Vec<String> = r
        .coordinates
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let d = r.kinds[i].dim();
            format!("{c} from {} to {}", q(r.from[i], d), q(r.to[i], d))
        })
        .collect();
    let _ = writeln!(
        s,
        "  searched: {} ({} equilibri{})",
        range.join(", "),
        r.equilibria.len(),
        if r.equilibria.len() == 1 { "um" } else { "a" }
    );
    let mut head: Vec<String> = vec!["#".into()];
    head.extend(r.coordinates.iter().cloned());
    head.push("type".into());
    head.push("eigenvalues (1/s)".into());
    if r.conservative {
        head.push("potential".into());
    }
    let mut t = Table::new(vec![head]);
    for (i, e) in r.equilibria.iter().enumerate() {
        let mut row = vec![format!("{}", i + 1)];
        for (k, x) in e.position.iter().enumerate() {
            row.push(q(*x, r.kinds[k].dim()));
        }
        let kind = if e.continuum_end {
            format!("{} (end of a continuum)", e.kind.word())
        } else {
            e.kind.word().to_string()
        };
        row.push(kind);
        let ev: Vec<String> = e.eigenvalues.iter().map(|l| complex(l.0, l.1)).collect();
        row.push(ev.join(", "));
        if r.conservative {
            row.push(
                e.potential
                    .map_or("-".into(), |v| q(v, Dim::new(1, 2, -2, 0))),
            );
        }
        t.row(row);
    }
    s.push_str(&t.render("  "));
    if let Some(e) = r.separatrix_energy {
        let _ = writeln!(
            s,
            "  separatrix energy (the lowest saddle's potential): {}",
            q(e, Dim::new(1, 2, -2, 0))
        );
    }
    if r.conservative {
        let _ = writeln!(
            s,
            "  conservative: an equilibrium with purely imaginary eigenvalues is a center"
        );
    }
}

pub(super) fn period(s: &mut String, r: &PeriodResult) {
    let d = r.kind.dim();
    let _ = writeln!(s, "  {}", r.method);
    let _ = writeln!(
        s,
        "  released from rest about the static equilibrium {} = {}; linear period {}",
        r.coordinate,
        q(r.equilibrium, d),
        q(r.linear_period, Dim::TIME)
    );
    let mut t = Table::new(vec![vec![
        "amplitude".into(),
        "period".into(),
        "frequency".into(),
        "Lindstedt-Poincare".into(),
        "frequency vs linear".into(),
    ]]);
    let rad_s = Dim::new(0, 0, -1, 1);
    for ((a, p), l) in r.amplitudes.iter().zip(&r.periods).zip(&r.lindstedt) {
        t.row(vec![
            q(*a, d),
            q(*p, Dim::TIME),
            q(TAU / p, rad_s),
            q(*l, rad_s),
            format!("{:+.2} %", 100.0 * (r.linear_period / p - 1.0)),
        ]);
    }
    s.push_str(&t.render("  "));
    for n in &r.notes {
        let _ = writeln!(s, "  {n}");
    }
}

pub(super) fn limit_cycle(s: &mut String, r: &LimitCycleResult) {
    let _ = writeln!(
        s,
        "  found by integration (Dormand-Prince 5(4) at 1e-10) to settled returns after {} cycles, refined by shooting ({} Newton steps with the monodromy matrix)",
        r.cycles, r.newton
    );
    let _ = writeln!(s, "  period {}", q(r.period, Dim::TIME));
    let mut head = vec!["coordinate".to_string(), "amplitude".to_string()];
    if r.averaged.is_some() {
        head.push("averaging".into());
    }
    let mut t = Table::new(vec![head]);
    for (i, c) in r.coordinates.iter().enumerate() {
        let d = r.kinds[i].dim();
        let mut row = vec![c.clone(), q(r.amplitude[i], d)];
        if let (Some((a, _)), 0) = (r.averaged, i) {
            row.push(q(a, d));
        } else if r.averaged.is_some() {
            row.push(String::new());
        }
        t.row(row);
    }
    s.push_str(&t.render("  "));
    if let Some((_, p)) = r.averaged {
        let _ = writeln!(s, "  averaging: period {}", q(p, Dim::TIME));
    }
    let mus: Vec<String> = r.multipliers.iter().map(|m| format_sig(*m, 4)).collect();
    let _ = writeln!(
        s,
        "  Floquet multipliers |mu| (the trivial 1 left out): {}; {}",
        if mus.is_empty() {
            "none".into()
        } else {
            mus.join(", ")
        },
        if r.stable {
            "stable (all inside the unit circle)"
        } else {
            "unstable"
        }
    );
}

pub(super) fn harmonic_balance(s: &mut String, r: &HarmonicBalanceResult) {
    let d = r.kind.dim();
    let rad_s = Dim::new(0, 0, -1, 1);
    let _ = writeln!(
        s,
        "  harmonic balance of `{}` driven by `{}`: a constant and {} harmonic{} (alternating frequency-time over the force laws), traced by pseudo-arclength continuation from {} to {}: {} points ({} steps, {} rejected); stability by {}",
        r.output,
        r.input,
        r.harmonics,
        if r.harmonics == 1 { "" } else { "s" },
        q(r.from, rad_s),
        q(r.to, rad_s),
        r.points.len(),
        r.steps,
        r.rejected,
        match r.stability {
            Stability::Hill => "Hill's method (the Floquet exponents of the balance)",
            Stability::Floquet => "the Floquet multipliers of the orbit (its variational equation integrated over a period)",
        },
    );
    if r.peak.0.is_finite() {
        let _ = writeln!(
            s,
            "  peak (stable): {} at {}",
            q(r.peak.0, d),
            q(r.peak.1, rad_s)
        );
    }
    if let Some(w) = r.backbone_at_peak {
        let _ = writeln!(
            s,
            "  backbone (the free, undamped motion by the same balance): {} at the peak's amplitude",
            q(w, rad_s)
        );
    }
    if r.folds.is_empty() {
        let _ = writeln!(s, "  no fold: the response is single-valued over the range");
    } else {
        let folds: Vec<String> = r
            .folds
            .iter()
            .map(|f| format!("{} ({})", q(f.w, rad_s), q(f.amplitude, d)))
            .collect();
        let _ = writeln!(s, "  folds (turning points): {}", folds.join(", "));
    }
    let sweep = |f: &crate::analysis::nonlinear::harmonic_balance::Fold| {
        if f.sweep_up {
            "sweeping up"
        } else {
            "sweeping down"
        }
    };
    if let Some(f) = &r.jump_down {
        let _ = writeln!(
            s,
            "  jump down at {} from {} ({}: the large branch ends)",
            q(f.w, rad_s),
            q(f.amplitude, d),
            sweep(f)
        );
    }
    if let Some(f) = &r.jump_up {
        let _ = writeln!(
            s,
            "  jump up at {} from {} ({}: the small branch ends)",
            q(f.w, rad_s),
            q(f.amplitude, d),
            sweep(f)
        );
    }
    if let Some(d) = r.drift {
        let _ = writeln!(
            s,
            "  check: integrated 20 periods from the peak's balanced state, the motion stays within {} of its amplitude",
            format_sig(d, 2)
        );
    }
    if let Some(sw) = &r.sweeps {
        let line = |dir: &str, jump: Option<(f64, f64)>, fold: Option<f64>| {
            match jump {
            Some((a, b)) => format!(
                "  check: a stepped sweep {dir} by integration ({} frequencies, each from the last state) jumps between {} and {}{}",
                sw.w.len(),
                q(a, rad_s),
                q(b, rad_s),
                fold.map_or(String::new(), |w| format!(" (the balance's fold: {})", q(w, rad_s)))
            ),
            None => format!("  check: a stepped sweep {dir} by integration makes no jump"),
        }
        };
        // Each sweep's fold: the one it reaches (the sweep-up fold is where w peaks).
        let fold_of = |up: bool| {
            [&r.jump_down, &r.jump_up]
                .into_iter()
                .flatten()
                .find(|f| f.sweep_up == up)
                .map(|f| f.w)
        };
        let _ = writeln!(s, "{}", line("up", sw.up_sweep_jump, fold_of(true)));
        let _ = writeln!(s, "{}", line("down", sw.down_sweep_jump, fold_of(false)));
    }
    if let Some(p) = &r.perturbation {
        // The nonzero terms as a signed sum ("0.93 m sin 0.671 t - 0.025 m cos 0.671 t").
        let big =
            p.x1.iter()
                .chain(std::iter::once(&p.x0))
                .fold(0.0f64, |m, c| m.max(c.0.abs()).max(c.1.abs()));
        let sum = |terms: &[(f64, String)]| -> String {
            let mut out = String::new();
            for (v, what) in terms.iter().filter(|(v, _)| v.abs() > 1e-12 * big) {
                let mag = q(v.abs(), d);
                if out.is_empty() {
                    out = format!("{}{mag}{what}", if *v < 0.0 { "-" } else { "" });
                } else {
                    out += &format!(" {} {mag}{what}", if *v < 0.0 { "-" } else { "+" });
                }
            }
            if out.is_empty() {
                "0".into()
            } else {
                out
            }
        };
        let wt = |h: usize| format_sig(h as f64 * p.w, 4);
        let x0 = sum(&[
            (p.x0.0, format!(" cos {} t", wt(1))),
            (p.x0.1, format!(" sin {} t", wt(1))),
        ]);
        let mut x1_terms = vec![(p.x1[0].0, String::new())];
        for (h, c) in p.x1.iter().enumerate().skip(1) {
            x1_terms.push((c.0, format!(" cos {} t", wt(h))));
            x1_terms.push((c.1, format!(" sin {} t", wt(h))));
        }
        let _ = writeln!(
            s,
            "  straightforward perturbation at the input's {} (damping and nonlinearity of the first order): x0 = {x0}, x1 = {}",
            q(p.w, rad_s),
            sum(&x1_terms)
        );
        let size = |c: &(f64, f64)| c.0.hypot(c.1);
        let x1_size: f64 = p.x1.iter().map(size).sum();
        if x1_size > 0.3 * size(&p.x0) {
            let _ = writeln!(
                s,
                "    x1 is not small beside x0 (the input is near a resonance, or the nonlinearity is strong there): the expansion does not hold; the balance does"
            );
        }
    }
    // The curve, thinned to about 30 rows, with every change of stability kept.
    let pts = &r.points;
    let every = (pts.len() / 30).max(1);
    let mut t = Table::new(vec![vec![
        "frequency".into(),
        "amplitude".into(),
        "|mu| max".into(),
        "stability".into(),
    ]]);
    for (i, p) in pts.iter().enumerate() {
        let change = i > 0 && pts[i - 1].stable != p.stable;
        if i % every == 0 || i + 1 == pts.len() || change {
            t.row(vec![
                q(p.w, rad_s),
                q(p.amplitude, d),
                if p.tested {
                    format_sig(p.multiplier, 4)
                } else {
                    "-".into()
                },
                if p.stable { "stable" } else { "unstable" }.into(),
            ]);
        }
    }
    s.push_str(&t.render("  "));
    for n in &r.notes {
        let _ = writeln!(s, "  {n}");
    }
}
