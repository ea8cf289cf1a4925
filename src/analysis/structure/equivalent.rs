//! `analysis equivalent`: a one-degree-of-freedom model as m_eq q'' + c_eq q' + k_eq q = F,
//! each coefficient the sum of its elements' contributions value * a^2, where a is the
//! kinematic factor du_port/dq (T = 1/2 m u'^2 with u = a q gives m a^2).

use crate::analysis::error::AnalysisError;
use crate::analysis::registry::{Analysis, Solved};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::Dof;
use crate::eval::{AnalysisDef, AnalysisKey, ZetaSpec};
use crate::model::CoordKind;
use crate::model::Lin;
use crate::units::Dim;

#[derive(Clone, Debug, PartialEq)]
pub struct Contribution {
    pub element: String,
    pub value: f64,
    pub value_dim: Dim,
    /// The kinematic factor and its unit (1 when the element acts on the coordinate itself).
    pub factor: f64,
    pub factor_dim: Dim,
    pub total: f64,
    pub derivation: Option<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct EquivalentResult {
    pub coordinate: String,
    pub kind: CoordKind,
    pub mass: f64,
    pub stiffness: f64,
    pub damping: f64,
    pub omega: f64,
    pub zeta: f64,
    pub static_deflection: Option<f64>,
    pub g: f64,
    pub mass_terms: Vec<Contribution>,
    pub stiffness_terms: Vec<Contribution>,
    pub damping_terms: Vec<Contribution>,
    /// Coordinates condensed into this one (contributions are then not per element).
    pub condensed: Vec<String>,
}

impl EquivalentResult {
    pub fn dims(&self) -> (Dim, Dim, Dim) {
        match self.kind {
            CoordKind::Translation => (Dim::MASS, Dim::new(1, 0, -2, 0), Dim::new(1, 0, -1, 0)),
            CoordKind::Rotation => (
                Dim::new(1, 2, 0, 0),
                Dim::new(1, 2, -2, -1),
                Dim::new(1, 2, -1, -1),
            ),
        }
    }
}

fn factor_of(lin: &Lin<Dof>, dof: usize) -> f64 {
    lin.terms
        .iter()
        .filter(|(d, _)| d.index() == dof)
        .map(|(_, k)| *k)
        .sum()
}

/// `analysis equivalent`.
pub struct Equivalent;

impl Analysis for Equivalent {
    fn word(&self) -> &'static str {
        "equivalent"
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[]
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let (r, q) = run(ctx, def)?;
        Ok(Solved::new(r, q))
    }
}

pub fn run(
    ctx: &Context,
    def: &AnalysisDef,
) -> Result<(EquivalentResult, Quantities), AnalysisError> {
    let dynamic = ctx.dynamic()?;
    let n = dynamic.n();
    if n != 1 || !dynamic.first_order.is_empty() {
        return Err(AnalysisError::NotOneDof {
            span: def.kind_span,
            dofs: n,
            help: "a model of several degrees of freedom has one natural frequency per mode: use `analysis modes`".into(),
        });
    }
    let a = ctx.assembled;
    let dof = dynamic.keep[0].index();
    let kind = a.dofs[dof].kind;
    let dof_dim = kind.dim().without_angles();
    let m = dynamic.m[(0, 0)];
    let k = dynamic.k[(0, 0)];
    let mut c = dynamic.c[(0, 0)];
    let per_element = dynamic.condensed.is_empty();
    let (md, kd, cd) = match kind {
        CoordKind::Translation => (Dim::MASS, Dim::new(1, 0, -2, 0), Dim::new(1, 0, -1, 0)),
        CoordKind::Rotation => (
            Dim::new(1, 2, 0, 0),
            Dim::new(1, 2, -2, -1),
            Dim::new(1, 2, -1, -1),
        ),
    };
    let contribution = |element: &str,
                        value: f64,
                        ekind: CoordKind,
                        lin: &Lin<Dof>,
                        which: Dim,
                        derivation: Option<String>| {
        let f = factor_of(lin, dof);
        let value_dim = which.mul(dof_dim.mul(dof_dim)).div(
            ekind
                .dim()
                .without_angles()
                .mul(ekind.dim().without_angles()),
        );
        let value_dim = if ekind == CoordKind::Rotation && which != md {
            Dim {
                rad: crate::units::Ratio::int(-1),
                ..value_dim
            }
        } else if ekind == CoordKind::Translation {
            Dim {
                rad: crate::units::Ratio::ZERO,
                ..value_dim
            }
        } else {
            value_dim
        };
        Contribution {
            element: element.to_string(),
            value,
            value_dim,
            factor: f,
            factor_dim: ekind.dim().without_angles().div(dof_dim),
            total: value * f * f,
            derivation,
        }
    };
    let mut mass_terms = Vec::new();
    let mut stiffness_terms = Vec::new();
    let mut damping_terms = Vec::new();
    if per_element {
        for i in &a.inertias {
            mass_terms.push(contribution(
                &i.element,
                i.value,
                i.kind,
                &i.lin,
                md,
                i.derivation.clone(),
            ));
        }
        for s in &a.springs {
            stiffness_terms.push(contribution(
                &s.element, s.value, s.kind, &s.delta, kd, None,
            ));
        }
        for b in &a.beam_springs {
            stiffness_terms.push(beam_contribution(b, dof, kd));
        }
        for d in &a.dampers {
            damping_terms.push(contribution(
                &d.element, d.value, d.kind, &d.delta, cd, None,
            ));
        }
        if let Some(r) = &a.rayleigh {
            damping_terms.push(Contribution {
                element: "Rayleigh alpha M + beta K".into(),
                value: r.alpha * m + r.beta * k,
                value_dim: cd,
                factor: 1.0,
                factor_dim: Dim::NONE,
                total: r.alpha * m + r.beta * k,
                derivation: None,
            });
        }
    }
    if let Some(mdamp) = &a.modal_damping {
        // On one DOF modal damping is a dashpot to ground: c = 2 zeta sqrt(k m).
        let z = match &mdamp.zeta {
            ZetaSpec::All(z) => *z,
            ZetaSpec::PerMode(zs) => zs.first().copied().unwrap_or(0.0),
        };
        let cz = 2.0 * z * (k.max(0.0) * m).sqrt();
        c += cz;
        damping_terms.push(Contribution {
            element: format!(
                "damping {{ zeta = {} }}: 2 zeta sqrt(k m)",
                crate::units::format_sig(z, 4)
            ),
            value: cz,
            value_dim: cd,
            factor: 1.0,
            factor_dim: Dim::NONE,
            total: cz,
            derivation: None,
        });
    }
    let omega = if k > 0.0 && m > 0.0 {
        (k / m).sqrt()
    } else {
        0.0
    };
    let zeta = if k > 0.0 && m > 0.0 {
        c / (2.0 * (k * m).sqrt())
    } else {
        0.0
    };
    let static_deflection = a.gravity.as_ref().and_then(|g| {
        let fg = dynamic.project(g);
        if k > 0.0 {
            Some((fg[0] / k).abs())
        } else {
            None
        }
    });
    let r = EquivalentResult {
        coordinate: a.dofs[dof].name.clone(),
        kind,
        mass: m,
        stiffness: k,
        damping: c,
        omega,
        zeta,
        static_deflection,
        g: a.g,
        mass_terms,
        stiffness_terms,
        damping_terms,
        condensed: dynamic.condensed.clone(),
    };
    let q = quantities(&r);
    Ok((r, q))
}

pub fn quantities(r: &EquivalentResult) -> Quantities {
    let (md, kd, cd) = r.dims();
    let mut q = Quantities::default();
    q.push("mass", Node::value(r.mass, md));
    q.push("stiffness", Node::value(r.stiffness, kd));
    q.push("damping", Node::value(r.damping, cd));
    q.push("frequency", Node::value(r.omega, Dim::new(0, 0, -1, 1)));
    q.push(
        "frequency_hz",
        Node::value(
            r.omega / (2.0 * std::f64::consts::PI),
            Dim::with_cycle(0, 0, -1, 0, 1),
        ),
    );
    q.push(
        "period",
        Node::value(
            if r.omega > 0.0 {
                2.0 * std::f64::consts::PI / r.omega
            } else {
                f64::INFINITY
            },
            Dim::TIME,
        ),
    );
    q.push("zeta", Node::value(r.zeta, Dim::NONE));
    q.push(
        "critical_damping",
        Node::value(2.0 * (r.stiffness.max(0.0) * r.mass).sqrt(), cd),
    );
    if r.zeta < 1.0 {
        q.push(
            "damped_frequency",
            Node::value(
                r.omega * (1.0 - r.zeta * r.zeta).sqrt(),
                Dim::new(0, 0, -1, 1),
            ),
        );
    }
    if let Some(d) = r.static_deflection {
        q.push("static_deflection", Node::value(d, r.kind.dim()));
    }
    q
}

/// A beam_spring on the one coordinate: k = f^T K_e f, f_i the coordinate's factor in
/// point i's displacement (for one point on the coordinate itself, k = 1 / a_11).
fn beam_contribution(
    b: &crate::model::BeamSpring<crate::assembly::Dof>,
    dof: usize,
    kd: Dim,
) -> Contribution {
    let n = b.points.len();
    let f: Vec<f64> = b.points.iter().map(|(_, l)| factor_of(l, dof)).collect();
    let total: f64 = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| f[i] * b.stiffness[i * n + j] * f[j])
                .sum::<f64>()
        })
        .sum();
    let at = |i: usize| {
        crate::units::format_quantity(crate::units::Quantity::new(b.positions[i], Dim::LENGTH))
    };
    let derivation = if n == 1 {
        format!(
            "1 / a, a = {}: the deflection at {} per unit load there; {}",
            crate::units::format_quantity(crate::units::Quantity::new(
                b.flexibility[0],
                Dim::new(-1, 0, 2, 0)
            )),
            at(0),
            b.description
        )
    } else {
        let pts: Vec<String> = (0..n)
            .map(|i| format!("{} at {}", b.points[i].0, at(i)))
            .collect();
        format!("f^T A^-1 f over {}; {}", pts.join(", "), b.description)
    };
    Contribution {
        element: b.element.clone(),
        value: total,
        value_dim: kd,
        factor: 1.0,
        factor_dim: Dim::NONE,
        total,
        derivation: Some(derivation),
    }
}
