//! The exact method on a large model with a lumped (diagonal) mass matrix and narrow K and C:
//! chains, lumped beams and frames numbered along their length.
//!
//! With z = [x, v] and z' = A z + B u, A = [[0, I], [-M^-1 K, -M^-1 C]], the step's
//! exponential e^(A h) = sum (A h)^j / j! is banded to round-off when the step is short
//! against the shortest period: A^j reaches j b coordinates (b the half-bandwidth of K and C),
//! and its weight falls like (w_max h)^j / j!. A few diagonals then hold e^(A h) to 1e-18 of
//! each block's largest entry, below the round-off of the product itself, so a step costs
//! O(n b') with no eigen decomposition and no dense x = Phi q, and any damping (not only a
//! proportional one) is exact.
//!
//! Each column of e^(A h) is the Taylor series applied to a unit vector, on a window that
//! widens by b per power. With the mass-weighted, frequency-balanced scaling
//! S = diag(w_s M^1/2, M^1/2), w_s^2 = ||M^-1/2 K M^-1/2||_inf, the scaled generator's norm is
//! at most theta = h (w_s + ||M^-1/2 C M^-1/2||_inf), and the series' remainder after K terms
//! at most theta^(K+1) / (K+1)! e^theta: the terms decrease from the start (no cancellation)
//! for theta <= 2, the limit of this route. Longer steps or wider bands go to the modal or
//! dense routes.
//!
//! Inputs are those of the dense route: held inputs through the gains of the augmented
//! exponential (G1 = sum h^(j+1)/(j+1)! A^j b, G2 = sum h^(j+1)/(j+2)! A^j b, linear hold
//! (G1 - G2) u0 + G2 u1), sinusoids as oscillator states (p, q) whose coupling block
//! F = sum h^j/j! P_j follows P_1 = [g, 0], P_(j+1) = A P_j + [g, 0] W^j, W the oscillator's
//! generator [[0, w], [-w, 0]] (the upper-right block of the powers of [[A, g e_p^T], [0, W]]).

use super::{jump_now, sinusoid, Breaks, Hold, Inputs, Recorder};
use crate::assembly::Bands;
use faer::Mat;

/// The widest K and C band this route takes, and its longest step in units of the balanced
/// norm (see the module note).
const MAX_BAND: usize = 8;
const MAX_THETA: f64 = 2.0;
/// Entries of e^(A h) below this fraction of their block's largest (mass-weighted) entry are
/// dropped: 2^-56, an eighth of the unit round-off of the product that uses them (and the
/// entries beyond the band fall off faster than geometrically, so their sum is as small).
const DROP: f64 = 1.3877787807814457e-17;

/// Diagonals -b..=b of an n x n matrix, each of length n: entry (i, i + off) at
/// [(off + b) n + i]; the slots that fall outside the matrix hold zeros.
#[derive(Clone)]
struct Diagonals {
    n: usize,
    b: usize,
    data: Vec<f64>,
}

impl Diagonals {
    fn zeros(n: usize, b: usize) -> Diagonals {
        Diagonals {
            n,
            b,
            data: vec![0.0; n * (2 * b + 1)],
        }
    }

    fn set(&mut self, i: usize, j: usize, v: f64) {
        let off = (j as isize - i as isize + self.b as isize) as usize;
        self.data[off * self.n + i] = v;
    }

    /// out += self x, one diagonal at a time: each pass is a zipped slice loop (vectorized).
    fn mul_add(&self, x: &[f64], out: &mut [f64]) {
        let (n, b) = (self.n, self.b);
        for (k, diag) in self.data.chunks_exact(n).enumerate() {
            // Entry (i, i + k - b): rows lo..hi have their column inside the matrix.
            let (lo, hi, shift) = if k < b {
                (b - k, n, -((b - k) as isize))
            } else {
                (0, n.saturating_sub(k - b), (k - b) as isize)
            };
            if lo >= hi {
                continue;
            }
            let xs = &x[(lo as isize + shift) as usize..(hi as isize + shift) as usize];
            for ((o, d), xv) in out[lo..hi].iter_mut().zip(&diag[lo..hi]).zip(xs) {
                *o += d * xv;
            }
        }
    }
}

/// A vector that is zero outside lo..lo + x.len(), in both halves (x and v) of the state.
struct Window {
    lo: usize,
    x: Vec<f64>,
    v: Vec<f64>,
}

impl Window {
    fn add_scaled(&self, s: f64, x: &mut [f64], v: &mut [f64]) {
        let hi = self.lo + self.x.len();
        for (o, w) in x[self.lo..hi].iter_mut().zip(&self.x) {
            *o += s * w;
        }
        for (o, w) in v[self.lo..hi].iter_mut().zip(&self.v) {
            *o += s * w;
        }
    }
}

/// The four blocks of e^(A h) interleaved for the step's product: rows in chunks of 8, and
/// per chunk and diagonal 32 coefficients (xx, xv, vx, vv, 8 rows each). The state is read
/// from vectors padded with b zeros before and after, so every row reads its 2b + 1 entries
/// with no bounds cases, and the 16 sums of a chunk stay in registers across all diagonals
/// (one pass over the coefficients, in order, instead of one pass per diagonal and block).
struct Kernel {
    b: usize,
    data: Vec<f64>,
}

impl Kernel {
    fn of(blocks: &[Diagonals; 4]) -> Kernel {
        let (n, b) = (blocks[0].n, blocks[0].b);
        let nd = 2 * b + 1;
        let chunks = n.div_ceil(8);
        let mut data = vec![0.0; chunks * nd * 32];
        for (blk, d) in blocks.iter().enumerate() {
            for k in 0..nd {
                for i in 0..n {
                    data[((i / 8) * nd + k) * 32 + blk * 8 + i % 8] = d.data[k * n + i];
                }
            }
        }
        Kernel { b, data }
    }

    /// (nx, nv) = Phi (x, v), all four padded by `pad` >= b (coordinate i at pad + i, and
    /// at least 8 ceil(n / 8) + 2 pad long).
    fn apply(&self, pad: usize, x: &[f64], v: &[f64], nx: &mut [f64], nv: &mut [f64]) {
        // Compiled for the widest SIMD the machine has (AVX2: 4 lanes); the sums are the
        // same plain multiply-adds in the same order on every machine, so are the results.
        struct Op<'a> {
            kernel: &'a Kernel,
            pad: usize,
            x: &'a [f64],
            v: &'a [f64],
            nx: &'a mut [f64],
            nv: &'a mut [f64],
        }
        impl pulp::WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _simd: S) {
                self.kernel
                    .apply_here(self.pad, self.x, self.v, self.nx, self.nv)
            }
        }
        pulp::Arch::new().dispatch(Op {
            kernel: self,
            pad,
            x,
            v,
            nx,
            nv,
        })
    }

    #[inline(always)]
    fn apply_here(&self, pad: usize, x: &[f64], v: &[f64], nx: &mut [f64], nv: &mut [f64]) {
        let nd = 2 * self.b + 1;
        let skip = pad - self.b;
        for (c, coef) in self.data.chunks_exact(nd * 32).enumerate() {
            let r0 = c * 8;
            let (x, v) = (&x[skip + r0..], &v[skip + r0..]);
            let (mut ax, mut av) = ([0.0f64; 8], [0.0f64; 8]);
            for (k, d) in coef.chunks_exact(32).enumerate() {
                let (d, xs, vs) = (&d[..32], &x[k..k + 8], &v[k..k + 8]);
                for l in 0..8 {
                    ax[l] += d[l] * xs[l] + d[8 + l] * vs[l];
                    av[l] += d[16 + l] * xs[l] + d[24 + l] * vs[l];
                }
            }
            nx[pad + r0..pad + r0 + 8].copy_from_slice(&ax);
            nv[pad + r0..pad + r0 + 8].copy_from_slice(&av);
        }
    }
}

/// One step length's discretization: the four blocks of e^(A h) (xx, xv, vx, vv), the held
/// inputs' gains on the step's start and end values, and per oscillator its coupling columns
/// and rotation (cos wh, sin wh).
struct Step {
    h: f64,
    phi: Kernel,
    ga: Vec<Window>,
    gb: Vec<Window>,
    osc: Vec<(Window, Window, f64, f64)>,
}

/// Work vectors of the series: two (x, v) pairs swapped at every power, zero outside the
/// current window.
struct Work {
    cur: (Vec<f64>, Vec<f64>),
    next: (Vec<f64>, Vec<f64>),
}

pub(super) struct BandedExact {
    n: usize,
    bw: usize,
    m: Vec<f64>,
    /// -M^-1 K and -M^-1 C by diagonals: the velocity rows of A.
    kn: Diagonals,
    cn: Diagonals,
    /// theta per unit step (the balanced norm of A).
    norm: f64,
    /// sqrt(m_i), for the mass-weighted size of an entry.
    root_m: Vec<f64>,
    /// (input, amplitude, w, phase) of each sinusoid carried as oscillator states.
    oscillators: Vec<(usize, f64, f64, f64)>,
    /// The inputs sampled at the step ends.
    held: Vec<usize>,
    /// Each input's force direction, sparse.
    d_cols: Vec<Vec<(usize, f64)>>,
    hold: Hold,
    cache: Vec<Step>,
}

impl BandedExact {
    /// The model's part of the route for steps up to h_max, or None when it does not fit: a
    /// mass matrix that is not diagonal and positive, a band wider than MAX_BAND, no
    /// stiffness, or a step too long for the series.
    /// `bands`, when known from the assembly, spares the scans of the dense matrices.
    pub(super) fn prepare(
        m: &Mat<f64>,
        c: &Mat<f64>,
        k: &Mat<f64>,
        h_max: f64,
        bands: Option<Bands>,
    ) -> Option<BandedExact> {
        let n = m.nrows();
        let scan = crate::numerics::banded::bandwidth;
        if n <= 40 || bands.map_or_else(|| scan(&[m]), |b| b.m) != 0 {
            return None;
        }
        let mv: Vec<f64> = (0..n).map(|i| m[(i, i)]).collect();
        if mv.iter().any(|x| !(*x > 0.0 && x.is_finite())) {
            return None;
        }
        let bw = bands.map_or_else(|| scan(&[k, c]), |b| b.kc);
        if bw > MAX_BAND || 4 * bw >= n {
            return None;
        }
        let root_m: Vec<f64> = mv.iter().map(|x| x.sqrt()).collect();
        let (mut kn, mut cn) = (Diagonals::zeros(n, bw), Diagonals::zeros(n, bw));
        let (mut rho_k, mut rho_c) = (0.0f64, 0.0f64);
        for i in 0..n {
            let (mut rk, mut rc) = (0.0, 0.0);
            for j in i.saturating_sub(bw)..(i + bw + 1).min(n) {
                kn.set(i, j, -k[(i, j)] / mv[i]);
                cn.set(i, j, -c[(i, j)] / mv[i]);
                let w = root_m[i] * root_m[j];
                rk += k[(i, j)].abs() / w;
                rc += c[(i, j)].abs() / w;
            }
            rho_k = rho_k.max(rk);
            rho_c = rho_c.max(rc);
        }
        if !(rho_k > 0.0 && rho_k.is_finite() && rho_c.is_finite()) {
            return None;
        }
        let norm = rho_k.sqrt() + rho_c;
        if norm * h_max > MAX_THETA || !(norm * h_max).is_finite() {
            return None;
        }
        Some(BandedExact {
            n,
            bw,
            m: mv,
            kn,
            cn,
            norm,
            root_m,
            oscillators: Vec::new(),
            held: Vec::new(),
            d_cols: Vec::new(),
            hold: Hold::Linear,
            cache: Vec::new(),
        })
    }

    /// The route with the run's inputs, or None when a sinusoid is too fast for the step's
    /// series or the discretization of the longest step is not narrow after all.
    pub(super) fn with_inputs(
        mut self,
        inputs: &Inputs,
        hold: Hold,
        h_max: f64,
    ) -> Option<BandedExact> {
        let nu = inputs.signals.len();
        // As in the dense route: sinusoids ride as oscillator states under the linear hold.
        self.oscillators = if hold == Hold::Linear {
            inputs
                .signals
                .iter()
                .enumerate()
                .filter_map(|(j, (sig, deriv))| {
                    sinusoid(sig, *deriv).map(|(a, w, ph)| (j, a, w, ph))
                })
                .collect()
        } else {
            Vec::new()
        };
        if self
            .oscillators
            .iter()
            .any(|o| o.2.abs() * h_max > 2.0 * MAX_THETA || !o.2.is_finite())
        {
            return None;
        }
        let oscillators = &self.oscillators;
        self.held = (0..nu)
            .filter(|j| !oscillators.iter().any(|o| o.0 == *j))
            .collect();
        self.d_cols = inputs.d_cols.clone();
        self.hold = hold;
        let first = self.discretize(h_max);
        if 4 * first.phi.b >= self.n {
            return None;
        }
        self.cache = vec![first];
        Some(self)
    }

    /// The number of series terms for theta = h norm: the remainder bound
    /// theta^(K+1)/(K+1)! e^theta under DROP.
    fn terms(theta: f64) -> usize {
        let mut term = theta;
        let mut k = 1usize;
        while term * theta.exp() > DROP && k < 60 {
            k += 1;
            term *= theta / k as f64;
        }
        k
    }

    /// (nx, nv) = h A (cx, cv) for (cx, cv) zero outside lo..hi; returns the new window.
    fn apply(
        &self,
        h: f64,
        lo: usize,
        hi: usize,
        cur: &(Vec<f64>, Vec<f64>),
        next: &mut (Vec<f64>, Vec<f64>),
    ) -> (usize, usize) {
        let (n, bw) = (self.n, self.bw);
        let (nlo, nhi) = (lo.saturating_sub(bw), (hi + bw).min(n));
        for i in nlo..nhi {
            next.0[i] = if (lo..hi).contains(&i) {
                h * cur.1[i]
            } else {
                0.0
            };
            let mut s = 0.0;
            // Entry (i, j) of a diagonal store sits at (j + bw - i) n + i.
            for j in i.saturating_sub(bw).max(lo)..(i + bw + 1).min(hi) {
                let at = (j + bw - i) * n + i;
                s += self.kn.data[at] * cur.0[j] + self.cn.data[at] * cur.1[j];
            }
            next.1[i] = h * s;
        }
        (nlo, nhi)
    }

    /// Powers (h A)^j s for j = 0..=terms of the start vector s (the work's `cur` pair on
    /// lo..hi), each passed to `visit(j, lo, hi, x, v)`; the work is left zeroed.
    fn powers(
        &self,
        h: f64,
        terms: usize,
        (mut lo, mut hi): (usize, usize),
        work: &mut Work,
        mut visit: impl FnMut(usize, usize, usize, &[f64], &[f64]),
    ) {
        visit(0, lo, hi, &work.cur.0, &work.cur.1);
        for j in 1..=terms {
            let (nlo, nhi) = self.apply(h, lo, hi, &work.cur, &mut work.next);
            for i in lo..hi {
                work.cur.0[i] = 0.0;
                work.cur.1[i] = 0.0;
            }
            std::mem::swap(&mut work.cur, &mut work.next);
            (lo, hi) = (nlo, nhi);
            visit(j, lo, hi, &work.cur.0, &work.cur.1);
        }
        for i in lo..hi {
            work.cur.0[i] = 0.0;
            work.cur.1[i] = 0.0;
        }
    }

    /// The state-space column of input j: (0, M^-1 d_j), and its window.
    fn input_column(&self, j: usize, work: &mut Work) -> (usize, usize) {
        let col = &self.d_cols[j];
        let lo = col.iter().map(|c| c.0).min().unwrap_or(0);
        let hi = col.iter().map(|c| c.0 + 1).max().unwrap_or(0).max(lo);
        for &(i, d) in col {
            work.cur.1[i] += d / self.m[i];
        }
        (lo, hi)
    }

    fn discretize(&self, h: f64) -> Step {
        let n = self.n;
        let terms = Self::terms(self.norm * h);
        let mut work = Work {
            cur: (vec![0.0; n], vec![0.0; n]),
            next: (vec![0.0; n], vec![0.0; n]),
        };
        // Factorials to 79! (about 9e116): more terms than any theta <= MAX_THETA needs.
        let mut fact = vec![1.0f64; 80];
        for j in 1..fact.len() {
            fact[j] = fact[j - 1] * j as f64;
        }
        // Column j of e^(A h) (half 0: the x unit vector, half 1: v) into `sum`, window lo..hi.
        let mut sum = (vec![0.0; n], vec![0.0; n]);
        let column = |j: usize, half: usize, work: &mut Work, sum: &mut (Vec<f64>, Vec<f64>)| {
            if half == 0 {
                work.cur.0[j] = 1.0;
            } else {
                work.cur.1[j] = 1.0;
            }
            let mut win = (j, j + 1);
            self.powers(h, terms, (j, j + 1), work, |p, lo, hi, x, v| {
                for i in lo..hi {
                    sum.0[i] += x[i] / fact[p];
                    sum.1[i] += v[i] / fact[p];
                }
                win = (lo, hi);
            });
            win
        };
        // Pass 1: the largest mass-weighted entry of each block at each distance |i - j|;
        // the columns are kept at full reach too when that fits in 64 MB (else pass 2
        // computes them again for the kept diagonals only).
        let reach = (terms * self.bw).min(n - 1);
        let mut size: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; reach + 1]);
        let mut wide = (4 * n * (2 * reach + 1) <= 1 << 23)
            .then(|| std::array::from_fn::<_, 4, _>(|_| Diagonals::zeros(n, reach)));
        // Block order: xx (x from x), xv (x from v), vx, vv: a column of half `half` (its
        // unit vector in x or in v) fills blocks `half` (its x rows) and 2 + half (v rows).
        for half in 0..2 {
            for j in 0..n {
                let (lo, hi) = column(j, half, &mut work, &mut sum);
                for i in lo..hi {
                    let d = i.abs_diff(j);
                    let w = self.root_m[i] / self.root_m[j];
                    let (bx, bv) = (half, 2 + half);
                    size[bx][d] = size[bx][d].max((sum.0[i] * w).abs());
                    size[bv][d] = size[bv][d].max((sum.1[i] * w).abs());
                    if let Some(wide) = &mut wide {
                        wide[bx].set(i, j, sum.0[i]);
                        wide[bv].set(i, j, sum.1[i]);
                    }
                    sum.0[i] = 0.0;
                    sum.1[i] = 0.0;
                }
            }
        }
        let band = (0..4)
            .map(|blk| {
                let top = size[blk].iter().copied().fold(0.0, f64::max);
                (0..=reach)
                    .rev()
                    .find(|&d| size[blk][d] > DROP * top)
                    .unwrap_or(0)
            })
            .max()
            .unwrap_or(0);
        let phi = match wide {
            // The kept diagonals are the middle 2 band + 1 of the stored 2 reach + 1.
            Some(wide) => wide.map(|w| Diagonals {
                n,
                b: band,
                data: w.data[(reach - band) * n..(reach + band + 1) * n].to_vec(),
            }),
            None => {
                let mut phi: [Diagonals; 4] = std::array::from_fn(|_| Diagonals::zeros(n, band));
                for half in 0..2 {
                    for j in 0..n {
                        let (lo, hi) = column(j, half, &mut work, &mut sum);
                        for i in lo..hi {
                            if i.abs_diff(j) <= band {
                                phi[half].set(i, j, sum.0[i]);
                                phi[2 + half].set(i, j, sum.1[i]);
                            }
                            sum.0[i] = 0.0;
                            sum.1[i] = 0.0;
                        }
                    }
                }
                phi
            }
        };
        // Held inputs: G1 and G2 from the same powers of A b.
        let mut ga = Vec::new();
        let mut gb = Vec::new();
        for &j in &self.held {
            let start = self.input_column(j, &mut work);
            let mut g1 = (vec![0.0; n], vec![0.0; n]);
            let mut g2 = (vec![0.0; n], vec![0.0; n]);
            let mut win = start;
            self.powers(h, terms + 2, start, &mut work, |p, lo, hi, x, v| {
                let (c1, c2) = (h / fact[p + 1], h / fact[p + 2]);
                for i in lo..hi {
                    g1.0[i] += c1 * x[i];
                    g1.1[i] += c1 * v[i];
                    g2.0[i] += c2 * x[i];
                    g2.1[i] += c2 * v[i];
                }
                win = (win.0.min(lo), win.1.max(hi));
            });
            let (lo, hi) = win;
            let cut = |g: &(Vec<f64>, Vec<f64>), s: f64| Window {
                lo,
                x: g.0[lo..hi]
                    .iter()
                    .zip(&g2.0[lo..hi])
                    .map(|(a, b)| a - s * b)
                    .collect(),
                v: g.1[lo..hi]
                    .iter()
                    .zip(&g2.1[lo..hi])
                    .map(|(a, b)| a - s * b)
                    .collect(),
            };
            // Linear hold: z1 = Phi z0 + (G1 - G2) u0 + G2 u1; a held input: G1 u0.
            match self.hold {
                Hold::Linear => {
                    ga.push(cut(&g1, 1.0));
                    gb.push(cut(&g2, 0.0));
                }
                _ => {
                    ga.push(cut(&g1, 0.0));
                    gb.push(Window {
                        lo,
                        x: vec![0.0; hi - lo],
                        v: vec![0.0; hi - lo],
                    });
                }
            }
        }
        // Oscillators: F = sum_(j>=1) Q_j / j!, Q_1 = h [g, 0], Q_(j+1) = h A Q_j + h [g, 0]
        // (h W)^j, g = amplitude M^-1 d (first row of (h W)^j rotates: (a, b) -> (-b, a) w h).
        let mut osc = Vec::new();
        for &(j, amp, w, _) in &self.oscillators {
            let theta = self.norm * h + w.abs() * h;
            let oterms = Self::terms(theta) + 2;
            let (glo, ghi) = self.input_column(j, &mut work);
            let g: Vec<f64> = work.cur.1[glo..ghi].iter().map(|x| amp * x).collect();
            for i in glo..ghi {
                work.cur.1[i] = 0.0;
            }
            // Q_j's two columns (p and q), each a (x, v) pair on lo..hi.
            let mut qp = (vec![0.0; n], vec![0.0; n]);
            let mut qq = (vec![0.0; n], vec![0.0; n]);
            let mut fp = (vec![0.0; n], vec![0.0; n]);
            let mut fq = (vec![0.0; n], vec![0.0; n]);
            let (mut lo, mut hi) = (glo, ghi);
            for (i, gi) in (glo..ghi).zip(&g) {
                qp.1[i] = h * gi;
            }
            let mut row = (1.0f64, 0.0f64);
            let mut next = (vec![0.0; n], vec![0.0; n]);
            for (p, fact_p) in fact.iter().enumerate().take(oterms + 1).skip(1) {
                for i in lo..hi {
                    fp.0[i] += qp.0[i] / fact_p;
                    fp.1[i] += qp.1[i] / fact_p;
                    fq.0[i] += qq.0[i] / fact_p;
                    fq.1[i] += qq.1[i] / fact_p;
                }
                if p == oterms {
                    break;
                }
                row = (-row.1 * w * h, row.0 * w * h);
                let (nlo, nhi) = self.apply(h, lo, hi, &qp, &mut next);
                std::mem::swap(&mut qp, &mut next);
                let _ = self.apply(h, lo, hi, &qq, &mut next);
                std::mem::swap(&mut qq, &mut next);
                (lo, hi) = (nlo, nhi);
                for (i, gi) in (glo..ghi).zip(&g) {
                    qp.1[i] += h * gi * row.0;
                    qq.1[i] += h * gi * row.1;
                }
            }
            let (wc, ws) = ((w * h).cos(), (w * h).sin());
            let take = |f: &(Vec<f64>, Vec<f64>)| Window {
                lo,
                x: f.0[lo..hi].to_vec(),
                v: f.1[lo..hi].to_vec(),
            };
            osc.push((take(&fp), take(&fq), wc, ws));
        }
        Step {
            h,
            phi: Kernel::of(&phi),
            ga,
            gb,
            osc,
        }
    }

    /// The cached discretization for step h (the last one's tried first).
    fn step_for(&mut self, h: f64, last: usize) -> usize {
        if self
            .cache
            .get(last)
            .is_some_and(|s| (s.h - h).abs() <= 1e-12 * h)
        {
            return last;
        }
        if let Some(i) = self.cache.iter().position(|s| (s.h - h).abs() <= 1e-12 * h) {
            return i;
        }
        let s = self.discretize(h);
        self.cache.push(s);
        self.cache.len() - 1
    }

    /// The half-bandwidth kept for the longest step.
    pub(super) fn band(&self) -> usize {
        self.cache.first().map_or(0, |s| s.phi.b)
    }

    /// a = M^-1 (f - K x - C v), f the held inputs' u and the oscillators' p.
    fn acceleration(&self, inputs_u: &[f64], p: &[f64], x: &[f64], v: &[f64], acc: &mut [f64]) {
        acc.iter_mut().for_each(|a| *a = 0.0);
        for (&j, u) in self.held.iter().zip(inputs_u) {
            for &(i, d) in &self.d_cols[j] {
                acc[i] += d * u / self.m[i];
            }
        }
        for (&(j, amp, ..), pj) in self.oscillators.iter().zip(p) {
            for &(i, d) in &self.d_cols[j] {
                acc[i] += amp * d * pj / self.m[i];
            }
        }
        self.kn.mul_add(x, acc);
        self.cn.mul_add(v, acc);
    }

    pub(super) fn run(
        &mut self,
        inputs: &Inputs,
        grid: &[f64],
        x0: &[f64],
        v0: &[f64],
        rec: &mut Recorder,
    ) {
        let n = self.n;
        let nh = self.held.len();
        let held_into = |held: &[usize], t: f64, out: &mut [f64]| {
            for (o, &j) in out.iter_mut().zip(held) {
                let (sig, deriv) = &inputs.signals[j];
                *o = if *deriv {
                    sig.derivative_at(t)
                } else {
                    sig.at(t)
                };
            }
        };
        let oscillators = self.oscillators.clone();
        let set_oscillators = |p: &mut [f64], q: &mut [f64], t: f64| {
            for (o, &(_, _, w, ph)) in oscillators.iter().enumerate() {
                (p[o], q[o]) = (w * t + ph).sin_cos();
            }
        };
        let no = oscillators.len();
        let (mut p, mut q) = (vec![0.0; no], vec![0.0; no]);
        set_oscillators(&mut p, &mut q, grid[0]);
        // The state halves padded for the kernel: coordinate i at pad + i, zeros around.
        let mut pad = self.cache.iter().map(|s| s.phi.b).max().unwrap_or(0);
        let padded = |pad: usize, from: &[f64]| {
            let mut out = vec![0.0; n.div_ceil(8) * 8 + 2 * pad];
            out[pad..pad + n].copy_from_slice(from);
            out
        };
        let (mut x, mut v) = (padded(pad, x0), padded(pad, v0));
        let (mut nx, mut nv) = (x.clone(), v.clone());
        let mut acc = vec![0.0; n];
        let (mut ua, mut ub) = (vec![0.0; nh], vec![0.0; nh]);
        let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
        let kick = |x: &mut [f64], v: &mut [f64], t: f64, rec: &mut Recorder| -> bool {
            match jump_now(inputs, t, eps) {
                Some(j) => {
                    rec.before_jump(x, v);
                    for (xi, d) in x.iter_mut().zip(&j.dx) {
                        *xi += d;
                    }
                    for (vi, d) in v.iter_mut().zip(&j.dv) {
                        *vi += d;
                    }
                    true
                }
                None => false,
            }
        };
        kick(&mut x[pad..pad + n], &mut v[pad..pad + n], grid[0], rec);
        held_into(&self.held, grid[0], &mut ua);
        self.acceleration(&ua, &p, &x[pad..pad + n], &v[pad..pad + n], &mut acc);
        rec.record(grid[0], &x[pad..pad + n], &v[pad..pad + n], &acc);
        let has_impulses = !inputs.jumps.is_empty();
        let acc_always = rec.trace.is_some() || rec.probes.iter().any(|p| p.c != 0.0);
        let mut breaks = Breaks::new(inputs);
        let mut carried = false;
        let mut idx = 0;
        for (step, w) in grid.windows(2).enumerate() {
            let (t0, t1) = (w[0], w[1]);
            let h = t1 - t0;
            idx = self.step_for(h, idx);
            if self.cache[idx].phi.b > pad {
                // A step length whose band is wider than the padding (not expected: a
                // shorter step has a narrower band): pad again.
                let wider = self.cache[idx].phi.b;
                x = padded(wider, &x[pad..pad + n]);
                v = padded(wider, &v[pad..pad + n]);
                (nx, nv) = (x.clone(), v.clone());
                pad = wider;
            }
            if nh > 0 {
                match self.hold {
                    Hold::Midpoint => held_into(&self.held, 0.5 * (t0 + t1), &mut ua),
                    _ if carried => std::mem::swap(&mut ua, &mut ub),
                    _ => held_into(&self.held, t0 + 1e-9 * h, &mut ua),
                }
            }
            let at_break = breaks.is_break(t1, 1e-9 * h);
            // At a breakpoint the step ends on the left limit; elsewhere the value is exact.
            if nh > 0 {
                held_into(
                    &self.held,
                    if at_break { t1 - 1e-9 * h } else { t1 },
                    &mut ub,
                );
            }
            carried = !at_break && !has_impulses;
            let st = &self.cache[idx];
            st.phi.apply(pad, &x, &v, &mut nx, &mut nv);
            let (sx, sv) = (&mut nx[pad..pad + n], &mut nv[pad..pad + n]);
            for ((a, b), (ja, jb)) in st.ga.iter().zip(&st.gb).zip(ua.iter().zip(&ub)) {
                a.add_scaled(*ja, sx, sv);
                if *jb != 0.0 {
                    b.add_scaled(*jb, sx, sv);
                }
            }
            for (o, (fp, fq, wc, ws)) in st.osc.iter().enumerate() {
                fp.add_scaled(p[o], sx, sv);
                fq.add_scaled(q[o], sx, sv);
                (p[o], q[o]) = (p[o] * wc + q[o] * ws, q[o] * wc - p[o] * ws);
            }
            std::mem::swap(&mut x, &mut nx);
            std::mem::swap(&mut v, &mut nv);
            // The oscillators are exact rotations up to round-off; re-anchoring them now and
            // then keeps that round-off from accumulating over millions of steps.
            if no > 0 && step % 256 == 255 {
                set_oscillators(&mut p, &mut q, t1);
            }
            if has_impulses {
                kick(&mut x[pad..pad + n], &mut v[pad..pad + n], t1, rec);
            }
            // The recorder reads accelerations for damper forces, samples and the trace
            // only: on other steps they are not formed.
            if acc_always || rec.wants_sample(t1) {
                self.acceleration(&ub, &p, &x[pad..pad + n], &v[pad..pad + n], &mut acc);
            }
            rec.record(t1, &x[pad..pad + n], &v[pad..pad + n], &acc);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::time::transient::{exact, time_grid, Recorder};
    use crate::eval::signal::PulseShape;
    use crate::eval::Signal;

    /// A 60-DOF chain with uneven masses and springs, two dashpots (damping not
    /// proportional), a harmonic force (an oscillator), a triangular pulse whose ends fall
    /// between steps (cut steps), an impulse and an initial displacement: the banded route
    /// against the dense exponential of the whole state space, which drops nothing.
    fn chain(n: usize) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
        let mass = |i: usize| 1.0 + 0.3 * ((i * 7) % 5) as f64;
        let stiff = |i: usize| 2000.0 + 400.0 * ((i * 3) % 7) as f64;
        let m = Mat::from_fn(n, n, |i, j| if i == j { mass(i) } else { 0.0 });
        let mut k = Mat::<f64>::zeros(n, n);
        let mut c = Mat::<f64>::zeros(n, n);
        for i in 0..n {
            // spring i joins i-1 (ground for i = 0) and i
            k[(i, i)] += stiff(i);
            if i > 0 {
                k[(i - 1, i - 1)] += stiff(i);
                k[(i, i - 1)] -= stiff(i);
                k[(i - 1, i)] -= stiff(i);
            }
        }
        for (a, b, cv) in [(10usize, 11usize, 3.0), (40, 41, 5.0)] {
            if b >= n {
                continue;
            }
            c[(a, a)] += cv;
            c[(b, b)] += cv;
            c[(a, b)] -= cv;
            c[(b, a)] -= cv;
        }
        c[(0, 0)] += 1.5;
        (m, c, k)
    }

    fn inputs(n: usize, hold_harmonic: bool) -> Inputs {
        let at = [12usize, 30, 45];
        let mut signals = vec![
            (
                Signal::Pulse {
                    shape: PulseShape::Triangular,
                    amplitude: 40.0,
                    duration: 0.0537,
                    start: 0.01234,
                },
                false,
            ),
            (
                Signal::Impulse {
                    magnitude: 0.2,
                    at: 0.03,
                },
                false,
            ),
        ];
        if hold_harmonic {
            signals.push((
                Signal::Harmonic {
                    amplitude: 15.0,
                    omega: 31.0,
                    phase: 0.3,
                },
                false,
            ));
        }
        let nu = signals.len();
        let d = Mat::from_fn(n, nu, |i, j| if i == at[j] { 1.0 } else { 0.0 });
        let mut impulse = vec![0.0; n];
        impulse[at[1]] = 0.2;
        Inputs {
            d,
            d_cols: (0..nu).map(|j| vec![(at[j], 1.0)]).collect(),
            signals,
            // Both routes apply the same velocity jump.
            jumps: vec![crate::analysis::time::transient::Jump {
                t: 0.03,
                dx: vec![0.0; n],
                dv: impulse,
            }],
            breakpoints: vec![0.01234, 0.01234 + 0.0537 / 2.0, 0.01234 + 0.0537, 0.03],
            names: (0..nu).map(|j| format!("F{j}")).collect(),
        }
    }

    fn compare(hold: Hold, h: f64) {
        let n = 60;
        let (m, c, k) = chain(n);
        let inputs = inputs(n, true);
        let grid = time_grid(h, 0.3, &inputs.breakpoints, &[0.1]);
        let mut x0 = vec![0.0; n];
        x0[5] = 1e-3;
        let v0 = vec![0.0; n];
        let mut dense = Recorder::new(n, &grid, &[0.1, 0.3], false);
        exact(&[], &m, &c, &k, &inputs, &grid, hold, &x0, &v0, &mut dense).unwrap();
        let h_max = grid.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        let mut route = BandedExact::prepare(&m, &c, &k, h_max, None)
            .and_then(|b| b.with_inputs(&inputs, hold, h_max))
            .expect("the chain fits the banded route");
        assert!(route.band() < 15, "band {}", route.band());
        let mut banded = Recorder::new(n, &grid, &[0.1, 0.3], false);
        route.run(&inputs, &grid, &x0, &v0, &mut banded);
        let scale = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let (px, pb) = (scale(&dense.peak), scale(&banded.peak));
        let worst = dense
            .peak
            .iter()
            .zip(&banded.peak)
            .map(|(a, b)| (a - b).abs() / px)
            .fold(0.0, f64::max);
        eprintln!(
            "{hold:?} h = {h}: band {}, worst peak difference {worst:e}",
            route.band()
        );
        for (a, b) in dense.peak.iter().zip(&banded.peak) {
            assert!((a - b).abs() <= 1e-12 * px, "peak {a} vs {b}");
        }
        assert!((px - pb).abs() <= 1e-12 * px);
        assert_eq!(dense.samples.len(), 2);
        for (s, t) in dense.samples.iter().zip(&banded.samples) {
            assert_eq!(s.t, t.t);
            for (u, w) in [(&s.x, &t.x), (&s.v, &t.v), (&s.a, &t.a)] {
                let sc = scale(u).max(1e-300);
                for (a, b) in u.iter().zip(w.iter()) {
                    assert!((a - b).abs() <= 1e-12 * sc, "t = {}: {a} vs {b}", s.t);
                }
            }
        }
    }

    #[test]
    fn banded_route_matches_the_dense_exponential_under_each_hold() {
        compare(Hold::Linear, 1e-3);
        compare(Hold::Constant, 1e-3);
        compare(Hold::Midpoint, 1e-3);
        // A step near the route's limit (theta about 1.6): more terms, a wider band.
        compare(Hold::Linear, 1e-2);
    }

    #[test]
    fn a_long_step_or_a_full_mass_matrix_leaves_the_route() {
        let n = 60;
        let (m, c, k) = chain(n);
        assert!(BandedExact::prepare(&m, &c, &k, 1.0, None).is_none());
        let mut full = m.clone();
        full[(3, 4)] = 0.1;
        full[(4, 3)] = 0.1;
        assert!(BandedExact::prepare(&full, &c, &k, 1e-3, None).is_none());
        let (m, c, k) = chain(30);
        assert!(BandedExact::prepare(&m, &c, &k, 1e-3, None).is_none());
    }
}
