//! `modes { method = exact }` on a model with members: the natural frequencies of the
//! lumped elements together with the members' exact dynamic stiffness, with no
//! discretization error (Williams & Wittrick 1971).
//!
//! The dynamic stiffness D(w) = K_l - w^2 M_l + sum_e A_e^T D_e(w) A_e assembles the lumped
//! part (every triplet before `Assembled::lumped_entries`) with the closed-form end stiffness
//! D_e of each uniform piece of a member (each finite element of the run's mesh: splitting a
//! uniform member and joining the pieces' exact stiffnesses is exact). The number of natural
//! frequencies below w is J(w) = sum_e J0_e(w) + s(D(w)), J0_e the piece's own natural
//! frequencies with both ends clamped and s the number of negative eigenvalues of D(w)
//! (from a pivoted LDL^T), so a bisection on J finds every frequency and misses none.
//! Shapes are null vectors of D(w_i) on the coordinates; along a member the exact field
//! between nodes; mass normalization integrates mu u(x)^2 along every piece.

use crate::analysis::eigen::modes::{quantities, DampingForm, Mode, ModesResult, Normalization};
use crate::analysis::error::AnalysisError;
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::{Assembled, Dof};
use crate::eval::{AnalysisDef, OptionValue};
use crate::model::member::MemberElement;
use crate::numerics::dense::symmetric_eigen;
use crate::numerics::members::{self as num, MemberError, Uniform};
use crate::units::{format_sig, Dim};
use faer::Mat;

/// Above this many coordinates the exact route is refused: every bisection step factors
/// D(w) (sparse from `SPARSE_FROM` on), a few hundred factorizations for a few modes.
const EXACT_LIMIT: usize = 200_000;

/// Modes counted by default on a model with members (sketch rule 15).
pub const DEFAULT_COUNT: usize = 5;

/// Whether `modes` takes the exact route: the model has members and the method is
/// `exact` or not given.
pub fn wanted(assembled: &Assembled, def: &AnalysisDef) -> bool {
    if assembled.member_elements.is_empty() {
        return false;
    }
    match def.option("method") {
        None => true,
        Some(OptionValue::Word(w)) => w.text == "exact",
        Some(_) => false,
    }
}

/// From this many coordinates on, D(w) is factored sparse (its pattern is that of the
/// assembled K and M) for the count and the shapes, not formed dense.
const SPARSE_FROM: usize = 100;

/// D(w) on the reduced coordinates, and the pieces' clamped count J0.
struct Pencil<'a> {
    n: usize,
    k: Mat<f64>,
    m: Mat<f64>,
    pieces: Vec<(&'a MemberElement<Dof>, Uniform)>,
    sparse: Option<SparseD>,
}

/// Null vectors of D(w), their Rayleigh quotients, and the norm of D(w).
type NullVectors = (Vec<Vec<f64>>, Vec<f64>, f64);

/// D(w) on a sparse pattern: the lumped K - w^2 M as a pencil whose pattern also holds
/// every member element's entries (at zero), and where each piece's D_e scatters.
struct SparseD {
    pattern: crate::numerics::sparse::Pencil,
    /// Per piece: (position in the values, row and column in D_e, weight).
    scatter: Vec<Vec<(usize, usize, usize, f64)>>,
}

impl SparseD {
    fn new(a: &Assembled, pieces: &[(&MemberElement<Dof>, Uniform)]) -> Option<SparseD> {
        let n = a.dofs.len();
        // The member entries of the triplets (after `lumped_entries`) at zero: pattern only.
        let pattern_of = |t: &crate::assembly::Triplets, upto: usize| -> Vec<(u32, u32, f64)> {
            t.entries
                .iter()
                .enumerate()
                .map(|(p, &(i, j, v))| (i, j, if p < upto { v } else { 0.0 }))
                .collect()
        };
        let k = pattern_of(&a.k, a.lumped_entries.1);
        let m = pattern_of(&a.m, a.lumped_entries.0);
        let pattern = crate::numerics::sparse::Pencil::new(n, &k, &m).ok()?;
        let mut scatter = Vec::with_capacity(pieces.len());
        for (e, _) in pieces {
            let nd = e.dofs.len();
            let mut s = Vec::new();
            for i in 0..nd {
                for j in 0..nd {
                    for &(r, kr) in &e.dofs[i].terms {
                        for &(c, kc) in &e.dofs[j].terms {
                            s.push((pattern.position(r.index(), c.index())?, i, j, kr * kc));
                        }
                    }
                }
            }
            scatter.push(s);
        }
        Some(SparseD { pattern, scatter })
    }
}

impl<'a> Pencil<'a> {
    fn new(a: &'a Assembled) -> Pencil<'a> {
        let n = a.dofs.len();
        let dense = |t: &crate::assembly::Triplets, upto: usize| {
            let mut x = Mat::<f64>::zeros(n, n);
            for &(i, j, v) in &t.entries[..upto.min(t.entries.len())] {
                x[(i as usize, j as usize)] += v;
            }
            x
        };
        let pieces: Vec<(&MemberElement<Dof>, Uniform)> =
            a.member_elements.iter().map(|e| (e, e.uniform)).collect();
        let sparse = if n >= SPARSE_FROM {
            SparseD::new(a, &pieces)
        } else {
            None
        };
        let (k, m) = if sparse.is_some() {
            (Mat::zeros(0, 0), Mat::zeros(0, 0))
        } else {
            (
                dense(&a.k, a.lumped_entries.1),
                dense(&a.m, a.lumped_entries.0),
            )
        };
        Pencil {
            n,
            m,
            k,
            pieces,
            sparse,
        }
    }

    /// D(w) as values on the sparse pattern.
    fn sparse_values(&self, s: &SparseD, w: f64) -> Result<Vec<f64>, MemberError> {
        let mut vals = s.pattern.combined(w * w);
        for ((_, u), sc) in self.pieces.iter().zip(&s.scatter) {
            let de = num::dynamic_stiffness(u, w)?;
            for &(p, i, j, wt) in sc {
                vals[p] += wt * de.get(i, j);
            }
        }
        Ok(vals)
    }

    /// The null vectors (`mult` of them) of D(w) by inverse iteration on the sparse
    /// factor of D just off w, with their Rayleigh quotients x^T D(w) x / x^T x.
    fn sparse_null(
        &self,
        s: &SparseD,
        w: f64,
        top: f64,
        mult: usize,
    ) -> Result<NullVectors, String> {
        let n = self.n;
        let at = self.sparse_values(s, w).map_err(|e| e.to_string())?;
        let norm = at
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let mut shift = if w > 0.0 {
            w * 1e-7
        } else {
            top.max(1.0) * 1e-6
        };
        let mut factor = None;
        for _ in 0..8 {
            let vals = self
                .sparse_values(s, w + shift)
                .map_err(|e| e.to_string())?;
            if let Ok(f) = s.pattern.factor_values(&vals) {
                factor = Some(f);
                break;
            }
            shift *= 3.0;
        }
        let factor = factor.ok_or("D(w) could not be factored near the root")?;
        // A block of `mult` vectors from a fixed, generic start.
        let mut block: Vec<Vec<f64>> = (0..mult)
            .map(|k| {
                (0..n)
                    .map(|i| ((i * 7919 + k * 104_729 + 13) % 1000) as f64 / 1000.0 - 0.5)
                    .collect()
            })
            .collect();
        for _ in 0..4 {
            for x in block.iter_mut() {
                factor.solve(x);
            }
            // Gram-Schmidt, twice for round-off.
            for _ in 0..2 {
                for k in 0..block.len() {
                    for l in 0..k {
                        let (done, rest) = block.split_at_mut(k);
                        let (xl, xk) = (&done[l], &mut rest[0]);
                        let d: f64 = xk.iter().zip(xl).map(|(a, b)| a * b).sum();
                        for (a, b) in xk.iter_mut().zip(xl) {
                            *a -= d * b;
                        }
                    }
                    let nk = block[k].iter().map(|v| v * v).sum::<f64>().sqrt();
                    if nk > 0.0 {
                        block[k].iter_mut().for_each(|v| *v /= nk);
                    }
                }
            }
        }
        let mut y = vec![0.0; n];
        let quotients = block
            .iter()
            .map(|x| {
                s.pattern.values_mul(&at, x, &mut y);
                x.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>()
            })
            .collect();
        Ok((block, quotients, norm))
    }

    fn matrix(&self, w: f64) -> Result<Mat<f64>, MemberError> {
        let w2 = w * w;
        let mut d =
            Mat::<f64>::from_fn(self.n, self.n, |i, j| self.k[(i, j)] - w2 * self.m[(i, j)]);
        for (e, u) in &self.pieces {
            let de = num::dynamic_stiffness(u, w)?;
            let nd = e.dofs.len();
            for i in 0..nd {
                for j in 0..nd {
                    let v = de.get(i, j);
                    if v == 0.0 {
                        continue;
                    }
                    for &(a, ka) in &e.dofs[i].terms {
                        for &(b, kb) in &e.dofs[j].terms {
                            d[(a.index(), b.index())] += v * ka * kb;
                        }
                    }
                }
            }
        }
        Ok(d)
    }

    /// J(w), nudging w off a piece's clamped frequency (where D has a pole).
    fn count(&self, w: f64) -> Result<usize, String> {
        let mut w = w;
        for _ in 0..8 {
            match self.count_at(w) {
                Ok(j) => return Ok(j),
                Err(MemberError::ClampedResonance(_)) => w *= 1.0 + 1e-10,
                Err(e) => return Err(e.to_string()),
            }
        }
        Err(format!(
            "the count could not be evaluated near {} rad/s",
            format_sig(w, 6)
        ))
    }

    fn count_at(&self, w: f64) -> Result<usize, MemberError> {
        let mut j0 = 0;
        for (_, u) in &self.pieces {
            j0 += num::clamped_count(u, w)?;
        }
        if let Some(s) = &self.sparse {
            let vals = self.sparse_values(s, w)?;
            // A zero pivot is a singular D: w is a root; move off it as at a pole.
            let f = s
                .pattern
                .factor_values(&vals)
                .map_err(|_| MemberError::ClampedResonance(w))?;
            return Ok(j0 + f.negative);
        }
        let d = self.matrix(w)?;
        let (neg, _, _) = num::symmetric_inertia(&d).map_err(|_| MemberError::Overflow)?;
        Ok(j0 + neg)
    }

    /// sum over the pieces of the integral of mu u(x)^2 for the shape x at w, plus x^T M_l x.
    fn modal_mass(&self, w: f64, x: &[f64]) -> Result<f64, MemberError> {
        let mut mass = 0.0;
        if let Some(s) = &self.sparse {
            // The pattern's M holds the lumped entries only (the members' at zero).
            let mut y = vec![0.0; self.n];
            s.pattern.m_mul(x, &mut y);
            mass = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        } else {
            for i in 0..self.n {
                for j in 0..self.n {
                    mass += x[i] * self.m[(i, j)] * x[j];
                }
            }
        }
        // Gauss-Legendre, 8 points: the field of one short piece is smooth.
        const G: [(f64, f64); 8] = [
            (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
            (-0.796_666_477_413_626_7, 0.222_381_034_453_374_48),
            (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
            (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
            (0.183_434_642_495_649_8, 0.362_683_783_378_362),
            (0.525_532_409_916_329, 0.313_706_645_877_887_3),
            (0.796_666_477_413_626_7, 0.222_381_034_453_374_48),
            (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
        ];
        for (e, u) in &self.pieces {
            let ends: Vec<f64> = e.dofs.iter().map(|d| d.dot(x)).collect();
            let l = u.length;
            let mut s = 0.0;
            for (xi, wt) in G {
                let (v, _) = num::field(u, w, &ends, 0.5 * l * (1.0 + xi))?;
                s += wt * v * v;
            }
            mass += u.inertia * 0.5 * l * s;
        }
        Ok(mass)
    }
}

/// sqrt(max K_ii / M_ii) over the coordinates with mass: about the highest natural
/// frequency of the assembled system, a scale that does not depend on the roots asked for.
fn diagonal_scale(a: &Assembled) -> f64 {
    let (k, m) = (a.k.diagonal(), a.m.diagonal());
    k.iter()
        .zip(&m)
        .filter(|(_, m)| **m > 0.0)
        .map(|(k, m)| (k / m).max(0.0))
        .fold(0.0f64, f64::max)
        .sqrt()
}

pub fn run(ctx: &Context, def: &AnalysisDef) -> Result<(ModesResult, Quantities), AnalysisError> {
    let a = ctx.assembled;
    let n = a.dofs.len();
    if n > EXACT_LIMIT {
        return Err(AnalysisError::Option {
            span: def.kind_span,
            message: format!(
                "the exact route factors the {n} x {n} dynamic stiffness at every bisection step; its limit is {EXACT_LIMIT} coordinates"
            ),
            label: "too many coordinates".into(),
            help: Some("use `method = fem` for a model this large".into()),
        });
    }
    let count = crate::analysis::options::count(def, "count")?.map_or(DEFAULT_COUNT, |(n, _)| n);
    let pencil = Pencil::new(a);
    let failed = |message: String| AnalysisError::Failed {
        span: def.span,
        message,
    };
    let mut evaluations = 0usize;
    let roots = num::wittrick_williams_roots(
        |w| {
            evaluations += 1;
            pencil.count(w)
        },
        count,
        1.0,
        num::DEFAULT_REL_TOL,
    )
    .map_err(|e| failed(format!("the exact natural frequencies: {e}")))?;
    let top = roots.last().copied().unwrap_or(0.0);
    // The count just above the highest frequency returned: the report states it.
    let above = top * (1.0 + 1e-9) + f64::MIN_POSITIVE;
    let j_above = pencil.count(above).map_err(failed)?;

    // The structure's nullity (a dense eigenvalue count of its unit-stiffness rows, O(n^3):
    // 1.5 s at 1,900 coordinates) is needed only when a root is near zero: against the
    // highest root asked for, or, when every root asked for may be rigid (a free beam's
    // two lowest), against the mesh's own scale sqrt(max K_ii/M_ii) (a rigid root comes out
    // about 1e-9 of it, the first elastic one above 1e-6 of it for meshes of hundreds of
    // elements).
    let w_diag = diagonal_scale(a);
    let zero_like = |r: f64| r <= 1e-4 * top.max(1e-300) || r <= 1e-6 * w_diag;
    let near_zero = roots.first().is_some_and(|r| zero_like(*r));
    let rigid_count = if near_zero {
        crate::analysis::eigen::modes::stiffness_nullity(a)
    } else {
        0
    };
    let mut modes = Vec::with_capacity(roots.len());
    let mut untrusted = Vec::new();
    let mut max_residual: f64 = 0.0;
    let mut i = 0;
    while i < roots.len() {
        // Rigid-body roots come out of the count at about sqrt(eps) of the scale (D(w) ~
        // K - w^2 M, K's null space known to round-off only): the structure says how
        // many there are (the nullity of the elastic rows, members in strain form).
        let rigid = i < rigid_count && zero_like(roots[i]);
        let w = if rigid { 0.0 } else { roots[i] };
        // Roots equal to round-off are one frequency of that multiplicity.
        let mut mult = 1;
        while i + mult < roots.len()
            && ((roots[i + mult] - roots[i]).abs() <= 1e-9 * roots[i + mult]
                || (rigid && i + mult < rigid_count && roots[i + mult] <= 1e-4 * top))
        {
            mult += 1;
        }
        // The null vectors of D(w): dense, or by inverse iteration on the sparse factor.
        let (vectors, quotients, dnorm, d) = match &pencil.sparse {
            Some(s) => {
                let (v, q, norm) = pencil.sparse_null(s, w, top, mult).map_err(failed)?;
                (v, q, norm, None)
            }
            None => {
                let d = pencil.matrix(w).map_err(|e| failed(e.to_string()))?;
                let (vals, vecs) = symmetric_eigen(&d).map_err(|e| failed(format!("{e:?}")))?;
                let mut order: Vec<usize> = (0..vals.len()).collect();
                order.sort_by(|&p, &q| vals[p].abs().total_cmp(&vals[q].abs()));
                let v: Vec<Vec<f64>> = order
                    .iter()
                    .take(mult)
                    .map(|&col| (0..n).map(|r| vecs[(r, col)]).collect())
                    .collect();
                let q = order.iter().take(mult).map(|&col| vals[col]).collect();
                let norm = d.norm_l2().max(f64::MIN_POSITIVE);
                (v, q, norm, Some(d))
            }
        };
        let d_values = match &pencil.sparse {
            Some(s) => Some(
                pencil
                    .sparse_values(s, w)
                    .map_err(|e| failed(e.to_string()))?,
            ),
            None => None,
        };
        for (k, (mut x, lambda)) in vectors.into_iter().zip(quotients).enumerate() {
            // A null vector of D(w): |lambda| tiny beside ||D||. Otherwise the mode lives
            // between the nodes (every piece clamped at the same frequency).
            let rel = lambda.abs() / dnorm;
            if rel > 1e-6 {
                untrusted.push(format!(
                    "mode {}: its shape lies between the nodes (no null vector of D(w) on the coordinates, {}); refine the mesh to see it",
                    i + k + 1,
                    format_sig(rel, 2)
                ));
            }
            let mm = pencil
                .modal_mass(w, &x)
                .map_err(|e| failed(e.to_string()))?;
            let scale = if mm > 0.0 { 1.0 / mm.sqrt() } else { 1.0 };
            // The sign rule: the largest component positive.
            let big = x
                .iter()
                .copied()
                .max_by(|p, q| p.abs().total_cmp(&q.abs()))
                .unwrap_or(1.0);
            let sign = if big < 0.0 { -1.0 } else { 1.0 };
            for v in x.iter_mut() {
                *v *= scale * sign;
            }
            let dx: Vec<f64> = match (&d, &d_values, &pencil.sparse) {
                (Some(d), _, _) => (0..n)
                    .map(|r| (0..n).map(|c| d[(r, c)] * x[c]).sum::<f64>())
                    .collect(),
                (None, Some(vals), Some(s)) => {
                    let mut y = vec![0.0; n];
                    s.pattern.values_mul(vals, &x, &mut y);
                    y
                }
                _ => vec![0.0; n],
            };
            let xn = x
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
                .max(f64::MIN_POSITIVE);
            let residual = dx.iter().map(|v| v * v).sum::<f64>().sqrt() / (dnorm * xn);
            max_residual = max_residual.max(residual);
            modes.push(Mode {
                omega2: w * w,
                omega: w,
                rigid,
                growth: None,
                shape: x.clone(),
                mass_shape: x,
                tied_shape: Vec::new(),
                residual,
                zeta: None,
                damped: None,
            });
        }
        i += mult;
    }
    let route = format!(
        "exact: the dynamic stiffness of {} uniform piece{} of {} member{} with the lumped elements; Wittrick-Williams count J = {} below {} rad/s ({} evaluations), so no frequency below it is missed",
        pencil.pieces.len(),
        if pencil.pieces.len() == 1 { "" } else { "s" },
        ctx.model.members.len(),
        if ctx.model.members.len() == 1 { "" } else { "s" },
        j_above,
        format_sig(above, 6),
        evaluations
    );
    let result = ModesResult {
        coordinates: a.dofs.iter().map(|d| d.name.clone()).collect(),
        tied: Vec::new(),
        kinds: a.dofs.iter().map(|d| d.kind).collect(),
        normalization: Normalization::Mass,
        modes,
        damping: DampingForm::None,
        damped: Vec::new(),
        real_roots: Vec::new(),
        loss_factors: None,
        condensed: Vec::new(),
        first_order: Vec::new(),
        total_dofs: n,
        max_residual,
        method: None,
        route: Some(route),
        untrusted,
    };
    let mut q = quantities(&result);
    if let Some(beta) = beta(ctx, &result) {
        q.push("beta", Node::values(&beta, Dim::NONE));
    }
    q.push("count_below", Node::values(&[j_above as f64], Dim::NONE));
    Ok((result, q))
}

/// `modes.beta[i]` of a model with one member: beta_i L = L (mu w_i^2 / EI)^(1/4) for a beam,
/// w_i L / c for a string, rod or shaft (sketch rule 15).
fn beta(ctx: &Context, r: &ModesResult) -> Option<Vec<f64>> {
    let [m] = ctx.model.members.as_slice() else {
        return None;
    };
    let u = &m.uniform;
    Some(
        r.modes
            .iter()
            .map(|mode| u.frequency_parameter(mode.omega).unwrap_or(f64::NAN))
            .collect(),
    )
}
