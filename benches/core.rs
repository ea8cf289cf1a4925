//! Speed benchmark of the vib core, without criterion: `cargo bench --bench core`.
//!
//! a. parse + evaluate + build + assemble of a generated 10,000-element chain
//!    (5,000 masses, 5,000 springs), each stage and the total; goal: total < 50 ms.
//! b. all modes (`generalized_symmetric` on the dense K, M) of 1,000- and 2,000-DOF
//!    chains with deterministically varied masses and stiffnesses, and the whole
//!    `vib run` modes pipeline (`driver::run_source`) for n = 1,000; compared with
//!    `scipy.linalg.eigh(K, M)` when benches/results/scipy.json exists
//!    (written by benches/run_scipy.sh); goal: no slower than scipy.
//! c. writes the exact K and M of the n = 1,000 and 2,000 chains, and vib's eigenvalues,
//!    to benches/results/ so that the scipy script solves the same matrices.
//! d. the FRF of a 200-DOF varied chain with Rayleigh damping (alpha = 0.1 1/s,
//!    beta = 1e-4 s), unit force on the last mass, displacement of the last mass, 2,000
//!    linearly spaced frequencies over [0.1, 65] rad/s: the whole `driver::run_source`
//!    with `analysis frf` (default method: modal, exact here) and with `method = direct`,
//!    plus the parse+assemble share; cross-checked against an independent tridiagonal
//!    (Thomas) solve at the 2,000 user frequencies; writes frf_K/M/C.txt, frf_w.txt and
//!    frf_vib.txt for scipy (`solve_banded` and dense `numpy.linalg.solve` per frequency);
//!    goal: faster than both scipy routes, by at least 5x over the banded solve.
//! e. time integration (`analysis transient`, whole `driver::run_source`): a 3-DOF chain,
//!    10^6 steps, `exact` and `newmark` (goal: under 0.1 s and faster than scipy lsim and
//!    solve_ivp RK45), and the 2,000-DOF chain of b with Rayleigh damping, 10^4 steps
//!    (estimated from 10^2 and 10^3 steps first, one run under a 600 s cap; goal: faster
//!    than scipy lsim, RK45 and BDF); writes transient3.json and tr2000_*.txt for scipy.
//!
//! Every figure is the median of several repetitions (wall clock, std::time::Instant).
//! `VIB_BENCH_REPS=N` overrides the repetition counts (useful for a quick look);
//! `VIB_BENCH_ONLY=a` runs part a only (for profiling it, e.g. under `perf record`);
//! `VIB_BENCH_ONLY=bc` runs parts a, b and c; `VIB_BENCH_ONLY=d` runs part d only. The direct FRF is slow: by default it is timed
//! (one run) when its estimate from two short probe runs is under 60 s at points = 2000,
//! else at points = 200 (scaled by the evaluation count) when that is under 60 s, else
//! only the estimate is printed; `VIB_BENCH_DIRECT=full|200|skip` forces one of the three.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use faer::{c64, Mat};
use vib::analysis::Node;
use vib::assembly::{self, Assembled};
use vib::driver::{self, Stop};
use vib::eval::{self, EvalOptions};
use vib::model;
use vib::numerics::dense::generalized_symmetric;
use vib::syntax;

const PIPELINE_GOAL_MS: f64 = 50.0;

fn reps(default: usize) -> usize {
    std::env::var("VIB_BENCH_REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&n: &usize| n > 0)
        .unwrap_or(default)
}

fn median(mut xs: Vec<Duration>) -> Duration {
    xs.sort();
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        (xs[n / 2 - 1] + xs[n / 2]) / 2
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Deterministic numbers in [0, 1) (a 64-bit LCG, top bits), so every run and every
/// machine builds the same model.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A fixed-base chain: ground - k1 - m1 - k2 - m2 - ... - kn - mn (2n elements).
/// `vary`: masses in [0.9, 1.1] kg and stiffnesses in [900, 1100] N/m, deterministically;
/// otherwise 1 kg and 1000 N/m everywhere.
fn chain_source(n: usize, vary: bool, analysis: Option<&str>) -> String {
    let mut rng = Lcg(0x5eed_0000_0000_0000 ^ n as u64);
    let mut s = String::with_capacity(n * 64);
    for i in 1..=n {
        let (m, k) = if vary {
            (0.9 + 0.2 * rng.next(), 900.0 + 200.0 * rng.next())
        } else {
            (1.0, 1000.0)
        };
        let from = if i == 1 {
            "ground".to_string()
        } else {
            format!("m{}", i - 1)
        };
        if vary {
            writeln!(s, "mass m{i} = {m:.6} kg").unwrap();
            writeln!(s, "spring k{i} = {k:.4} N/m between {from} and m{i}").unwrap();
        } else {
            writeln!(s, "mass m{i} = {m} kg").unwrap();
            writeln!(s, "spring k{i} = {k} N/m between {from} and m{i}").unwrap();
        }
    }
    if let Some(a) = analysis {
        writeln!(s, "{a}").unwrap();
    }
    s
}

fn opts() -> EvalOptions<'static> {
    EvalOptions {
        files: &vib::eval::NoFiles,
        bindings: &[],
        analyses: vib::analysis::registry::schemas(),
    }
}

/// The four front stages, checked for errors; returns the assembly.
fn front(source: &str) -> Assembled {
    let parsed = syntax::parse(source);
    assert!(
        parsed.errors.is_empty(),
        "syntax errors: {}",
        parsed.errors.len()
    );
    let ev = eval::evaluate(&parsed.file, &opts());
    assert!(ev.errors.is_empty(), "eval errors: {}", ev.errors.len());
    let built = model::build(&ev.program);
    assert!(
        built.errors.is_empty(),
        "model errors: {}",
        built.errors.len()
    );
    assembly::assemble(
        &built.model,
        ev.program.modal_damping.as_ref(),
        ev.program.rayleigh.as_ref(),
    )
}

struct StageTimes {
    parse: Vec<Duration>,
    eval: Vec<Duration>,
    build: Vec<Duration>,
    assemble: Vec<Duration>,
    total: Vec<Duration>,
}

fn bench_pipeline(source: &str, reps: usize) -> (StageTimes, usize, usize) {
    let mut t = StageTimes {
        parse: vec![],
        eval: vec![],
        build: vec![],
        assemble: vec![],
        total: vec![],
    };
    let mut dofs = 0;
    let mut entries = 0;
    // One untimed warm-up run.
    for rep in 0..=reps {
        let t0 = Instant::now();
        let parsed = syntax::parse(source);
        let t1 = Instant::now();
        assert!(
            parsed.errors.is_empty(),
            "syntax errors: {}",
            parsed.errors.len()
        );
        let ev = eval::evaluate(&parsed.file, &opts());
        let t2 = Instant::now();
        assert!(ev.errors.is_empty(), "eval errors: {}", ev.errors.len());
        let built = model::build(&ev.program);
        let t3 = Instant::now();
        assert!(
            built.errors.is_empty(),
            "model errors: {}",
            built.errors.len()
        );
        let a = assembly::assemble(
            &built.model,
            ev.program.modal_damping.as_ref(),
            ev.program.rayleigh.as_ref(),
        );
        let t4 = Instant::now();
        dofs = a.dofs.len();
        entries = a.k.entries.len() + a.m.entries.len();
        // Dropping the stage outputs is not timed.
        std::hint::black_box(&a);
        drop(a);
        drop(built);
        drop(ev);
        drop(parsed);
        if rep == 0 {
            continue;
        }
        t.parse.push(t1 - t0);
        t.eval.push(t2 - t1);
        t.build.push(t3 - t2);
        t.assemble.push(t4 - t3);
        t.total.push(t4 - t0);
    }
    (t, dofs, entries)
}

/// Checks that `a` is exactly symmetric tridiagonal and returns (diagonal, sub-diagonal).
fn tridiagonal(a: &Mat<f64>, what: &str) -> (Vec<f64>, Vec<f64>) {
    let n = a.nrows();
    for j in 0..n {
        for i in 0..n {
            let v = a[(i, j)];
            if i.abs_diff(j) > 1 {
                assert!(v == 0.0, "{what}[{i},{j}] = {v} outside the tridiagonal");
            } else {
                assert!(v == a[(j, i)], "{what} not exactly symmetric at ({i},{j})");
            }
        }
    }
    let d = (0..n).map(|i| a[(i, i)]).collect();
    let e = (1..n).map(|i| a[(i, i - 1)]).collect();
    (d, e)
}

/// Matrix file: line 1 `n`, line 2 the n diagonal entries, line 3 the n-1 sub-diagonal
/// entries (= super-diagonal), shortest round-trip decimal, so the values read back are
/// bit-identical.
fn write_tridiagonal(path: &Path, d: &[f64], e: &[f64]) {
    let mut s = String::new();
    writeln!(s, "{}", d.len()).unwrap();
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    writeln!(s, "{}", join(d)).unwrap();
    writeln!(s, "{}", join(e)).unwrap();
    std::fs::write(path, s).unwrap();
}

fn write_eigs(path: &Path, lambdas: &[f64]) {
    let mut s = String::new();
    for l in lambdas {
        writeln!(s, "{l:?}").unwrap();
    }
    std::fs::write(path, s).unwrap();
}

/// Reads `median_s` of the entry `n<N>` from scipy.json.
fn scipy_median(json: &Option<serde_json::Value>, n: usize) -> Option<f64> {
    json.as_ref()?
        .get(format!("n{n}"))?
        .get("median_s")?
        .as_f64()
}

fn main() {
    // `cargo bench` passes `--bench`; accept and ignore any arguments.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let results = root.join("benches").join("results");
    std::fs::create_dir_all(&results).unwrap();
    println!(
        "vib core benchmark ({} profile, {} threads available)",
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
    println!();

    // ---- a. front stages on a 10,000-element chain ------------------------------------
    let n_front = 5000;
    let src = chain_source(n_front, false, None);
    let r = reps(11);
    let (t, dofs, entries) = bench_pipeline(&src, r);
    println!(
        "a. parse + evaluate + build + assemble: chain of {} elements ({} masses, {} springs), \
         {} DOF, {} K+M triplets, {} KiB source; median of {r}",
        2 * n_front,
        n_front,
        n_front,
        dofs,
        entries,
        src.len() / 1024
    );
    println!(
        "   {:<10} {:>10} {:>10} {:>10}",
        "stage", "median ms", "min ms", "max ms"
    );
    for (name, v) in [
        ("parse", &t.parse),
        ("evaluate", &t.eval),
        ("build", &t.build),
        ("assemble", &t.assemble),
        ("total", &t.total),
    ] {
        let min = v.iter().min().copied().unwrap_or_default();
        let max = v.iter().max().copied().unwrap_or_default();
        println!(
            "   {:<10} {:>10.2} {:>10.2} {:>10.2}",
            name,
            ms(median(v.clone())),
            ms(min),
            ms(max)
        );
    }
    let total = ms(median(t.total.clone()));
    println!(
        "   goal: total < {PIPELINE_GOAL_MS} ms -> {} ({:.2} ms, {:.2}x the goal)",
        if total < PIPELINE_GOAL_MS {
            "PASS"
        } else {
            "MISS"
        },
        total,
        total / PIPELINE_GOAL_MS
    );
    println!();
    if std::env::var("VIB_BENCH_ONLY").is_ok_and(|v| v == "a") {
        return;
    }

    // ---- b + c. all modes of 1,000- and 2,000-DOF chains ------------------------------
    let scipy_path = results.join("scipy.json");
    let scipy: Option<serde_json::Value> = std::fs::read_to_string(&scipy_path)
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    let only = std::env::var("VIB_BENCH_ONLY").unwrap_or_default();
    if only.is_empty() || only == "bc" {
        part_bc(&results, &scipy_path, &scipy);
    }
    if only.is_empty() || only == "d" {
        part_d(&results, &scipy_path, &scipy);
        println!();
    }
    if only.is_empty() || only == "e" {
        part_e(&results, &scipy_path, &scipy);
    }
}

fn part_bc(results: &Path, scipy_path: &Path, scipy: &Option<serde_json::Value>) {
    println!(
        "b. all modes: generalized_symmetric(K, M) on dense K, M (varied chain); median of runs"
    );
    let mut rows = Vec::new();
    for (n, default_reps) in [(1000usize, 5usize), (2000, 3)] {
        let a = front(&chain_source(n, true, None));
        assert_eq!(a.dofs.len(), n);
        let k = a.k.to_dense();
        let m = a.m.to_dense();
        let (kd, ke) = tridiagonal(&k, "K");
        let (md, me) = tridiagonal(&m, "M");
        write_tridiagonal(&results.join(format!("K_{n}.txt")), &kd, &ke);
        write_tridiagonal(&results.join(format!("M_{n}.txt")), &md, &me);
        let r = reps(default_reps);
        let mut times = Vec::new();
        let mut lambdas = Vec::new();
        for _ in 0..r {
            let t0 = Instant::now();
            let (l, phi) = generalized_symmetric(&k, &m).expect("eigen-solution");
            times.push(t0.elapsed());
            std::hint::black_box(&phi);
            lambdas = l;
        }
        assert_eq!(lambdas.len(), n);
        write_eigs(&results.join(format!("vib_eigs_{n}.txt")), &lambdas);
        rows.push((
            format!("generalized_symmetric n={n}"),
            n,
            r,
            median(times),
            true,
        ));
    }
    // The whole `vib run` equivalent for n = 1000, `analysis modes`.
    {
        let n = 1000;
        let src = chain_source(n, true, Some("analysis modes"));
        let r = reps(3);
        let mut times = Vec::new();
        for _ in 0..r {
            let t0 = Instant::now();
            let out = driver::run_source("chain1000.vib", &src, None, &driver::Options::default());
            times.push(t0.elapsed());
            assert_eq!(
                out.stop,
                Stop::Done,
                "run_source failed with {} errors",
                out.errors()
            );
            std::hint::black_box(&out.runs);
        }
        rows.push((
            format!("run_source modes n={n}"),
            n,
            r,
            median(times),
            false,
        ));
    }
    println!(
        "   {:<30} {:>5} {:>10} {:>10} {:>10}  goal: no slower than scipy eigh(K, M)",
        "case", "runs", "vib s", "scipy s", "vib/scipy"
    );
    for (name, n, r, t, direct) in &rows {
        let s = t.as_secs_f64();
        match scipy_median(scipy, *n) {
            Some(sp) => {
                let ratio = s / sp;
                let verdict = if !direct {
                    "(whole pipeline, for reference)".to_string()
                } else if ratio <= 1.0 {
                    "PASS".to_string()
                } else {
                    format!("MISS ({:.0}% slower)", (ratio - 1.0) * 100.0)
                };
                println!(
                    "   {:<30} {:>5} {:>10.4} {:>10.4} {:>10.2}  {}",
                    name, r, s, sp, ratio, verdict
                );
            }
            None => println!(
                "   {:<30} {:>5} {:>10.4} {:>10} {:>10}  -",
                name, r, s, "-", "-"
            ),
        }
    }
    if scipy.is_none() {
        println!(
            "   (no {} yet: run `bash benches/run_scipy.sh`, then this bench again, for the ratios)",
            scipy_path.display()
        );
    } else if let Some(v) = scipy.as_ref().and_then(|j| j.get("versions")) {
        println!("   scipy reference: {v}");
    }
    println!();
    println!(
        "c. wrote K_N.txt, M_N.txt and vib_eigs_N.txt (N = 1000, 2000) to {}",
        results.display()
    );
}

// ---- d. FRF of a 200-DOF chain at 2,000 frequencies -----------------------------------

const FRF_N: usize = 200;
const FRF_POINTS: usize = 2000;
const FRF_FROM: f64 = 0.1;
const FRF_TO: f64 = 65.0;
const FRF_ALPHA: f64 = 0.1;
const FRF_BETA: f64 = 1e-4;
const FRF_GOAL_X: f64 = 5.0;
const DIRECT_CAP_S: f64 = 60.0;

/// The part-d chain (masses and springs varied as in part b, seeded by n = 200), Rayleigh
/// damping, a 1 N harmonic force on the last mass, and optionally an `analysis frf`.
fn frf_source(frf: Option<(f64, f64, usize, Option<&str>)>) -> String {
    let n = FRF_N;
    let mut extra = format!(
        "damping {{ alpha = {FRF_ALPHA} 1/s, beta = {FRF_BETA} s }}\n\
         force F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m{n}"
    );
    if let Some((from, to, points, method)) = frf {
        let method = method.map_or(String::new(), |m| format!(", method = {m}"));
        write!(
            extra,
            "\nanalysis frf {{ input = F, output = m{n}, from = {from} rad/s, to = {to} rad/s, \
             points = {points}{method} }}"
        )
        .unwrap();
    }
    chain_source(n, true, Some(&extra))
}

fn node_values(node: Option<&Node>, what: &str) -> Vec<f64> {
    match node {
        Some(Node::List { items, .. }) => items
            .iter()
            .map(|it| match it {
                Node::Value { value, .. } => *value,
                _ => panic!("{what}: not a value"),
            })
            .collect(),
        _ => panic!("{what}: missing or not a list"),
    }
}

/// What one FRF run returned.
struct FrfRun {
    time: Duration,
    method: String,
    omegas: Vec<f64>,
    h: Vec<c64>,
    /// Function evaluations H(w) the run made: the grid plus the peak refinements
    /// (60 golden-section steps of 2 evaluations, 1 at the peak, 80 bisection steps for
    /// each half-power point found; a peak without a bandwidth is counted with one).
    evals: usize,
    peaks: usize,
}

fn run_frf(source: &str) -> FrfRun {
    let t0 = Instant::now();
    let out = driver::run_source("frf200.vib", source, None, &driver::Options::default());
    let time = t0.elapsed();
    assert_eq!(
        out.stop,
        Stop::Done,
        "run_source failed with {} errors",
        out.errors()
    );
    let run = &out.runs[0];
    let q = &run.quantities;
    let omegas = node_values(q.get("frequency"), "frequency");
    let re = node_values(q.get("real"), "real");
    let im = node_values(q.get("imag"), "imag");
    let bw = node_values(q.get("bandwidth"), "bandwidth");
    let method = match run.result::<vib::analysis::frequency::frf::FrfResult>() {
        Some(r) => r.method.clone(),
        None => panic!("not an frf output"),
    };
    let evals = omegas.len()
        + bw.iter()
            .map(|b| if b.is_finite() { 121 + 160 } else { 121 + 80 })
            .sum::<usize>();
    FrfRun {
        time,
        method,
        h: re.iter().zip(&im).map(|(&r, &i)| c64::new(r, i)).collect(),
        omegas,
        evals,
        peaks: bw.len(),
    }
}

/// Z(w) x = e_last for symmetric tridiagonal K, M, C (diagonals d, sub-diagonals e):
/// Thomas algorithm (no pivoting) in complex arithmetic; returns x_last.
fn thomas_last(
    k: &(Vec<f64>, Vec<f64>),
    m: &(Vec<f64>, Vec<f64>),
    c: &(Vec<f64>, Vec<f64>),
    w: f64,
) -> c64 {
    let n = k.0.len();
    let w2 = w * w;
    let z = |kk: f64, mm: f64, cc: f64| c64::new(kk - w2 * mm, w * cc);
    // Forward elimination: only the modified diagonal is needed, the right-hand side is
    // zero until the last row.
    let mut dd = z(k.0[0], m.0[0], c.0[0]);
    for i in 1..n {
        let e = z(k.1[i - 1], m.1[i - 1], c.1[i - 1]);
        dd = z(k.0[i], m.0[i], c.0[i]) - e * e / dd;
    }
    c64::new(1.0, 0.0) / dd
}

fn scipy_frf(json: &Option<serde_json::Value>, route: &str) -> Option<f64> {
    json.as_ref()?
        .get("frf200")?
        .get(route)?
        .get("median_s")?
        .as_f64()
}

fn part_d(results: &Path, scipy_path: &Path, scipy: &Option<serde_json::Value>) {
    let n = FRF_N;
    println!(
        "d. FRF of a {n}-DOF chain (varied as in b, Rayleigh alpha = {FRF_ALPHA} 1/s, beta = {FRF_BETA} s), \
         1 N on m{n}, displacement of m{n}, {FRF_POINTS} points over [{FRF_FROM}, {FRF_TO}] rad/s"
    );

    // Matrices for the cross-check and for scipy.
    let a = front(&frf_source(None));
    assert_eq!(a.dofs.len(), n);
    let kt = tridiagonal(&a.k.to_dense(), "K");
    let mt = tridiagonal(&a.m.to_dense(), "M");
    let ct = tridiagonal(&a.c.to_dense(), "C");
    // C really is alpha M + beta K.
    let mut c_err = 0.0f64;
    for (cv, (mv, kv)) in
        ct.0.iter()
            .chain(&ct.1)
            .zip(mt.0.iter().chain(&mt.1).zip(kt.0.iter().chain(&kt.1)))
    {
        let want = FRF_ALPHA * mv + FRF_BETA * kv;
        c_err = c_err.max((cv - want).abs() / want.abs().max(1e-300));
    }
    assert!(
        c_err < 1e-14,
        "C differs from alpha M + beta K by {c_err:e}"
    );
    write_tridiagonal(&results.join("frf_K.txt"), &kt.0, &kt.1);
    write_tridiagonal(&results.join("frf_M.txt"), &mt.0, &mt.1);
    write_tridiagonal(&results.join("frf_C.txt"), &ct.0, &ct.1);
    // The user's grid, computed as vib computes it.
    let user: Vec<f64> = (0..FRF_POINTS)
        .map(|i| {
            let u = i as f64 / (FRF_POINTS - 1) as f64;
            FRF_FROM + (FRF_TO - FRF_FROM) * u
        })
        .collect();
    {
        let mut s = String::new();
        for w in &user {
            writeln!(s, "{w:?}").unwrap();
        }
        std::fs::write(results.join("frf_w.txt"), s).unwrap();
    }

    // Parse + evaluate + build + assemble share: the same model without the analysis.
    let src_front = frf_source(None);
    let r = reps(11);
    let mut tf = Vec::new();
    for rep in 0..=r {
        let t0 = Instant::now();
        let out = driver::run_source("frf200.vib", &src_front, None, &driver::Options::default());
        let t = t0.elapsed();
        assert_eq!(out.stop, Stop::Done);
        std::hint::black_box(&out.runs);
        if rep > 0 {
            tf.push(t);
        }
    }
    let t_front = median(tf);

    // Modal (the default method), median of runs after a warm-up.
    let src_modal = frf_source(Some((FRF_FROM, FRF_TO, FRF_POINTS, None)));
    let r = reps(7);
    let mut times = Vec::new();
    let mut modal = run_frf(&src_modal);
    for _ in 0..r {
        modal = run_frf(&src_modal);
        times.push(modal.time);
    }
    let t_modal = median(times);
    assert!(
        modal.method.starts_with("modal"),
        "default method: {}",
        modal.method
    );

    // Cross-check at the user's frequencies, which are all in vib's (sorted) list.
    let t0 = Instant::now();
    let mut h_th = Vec::with_capacity(FRF_POINTS);
    for &w in &user {
        h_th.push(thomas_last(&kt, &mt, &ct, w));
    }
    let t_thomas = t0.elapsed();
    std::hint::black_box(&h_th);
    let mut j = 0;
    let mut vib_user = Vec::with_capacity(FRF_POINTS);
    for &w in &user {
        while j < modal.omegas.len() && modal.omegas[j] < w * (1.0 - 1e-12) {
            j += 1;
        }
        assert!(
            j < modal.omegas.len() && (modal.omegas[j] - w).abs() <= 1e-12 * w,
            "user frequency {w} not in vib's list"
        );
        vib_user.push(modal.h[j]);
    }
    let (mut rel_mag, mut rel_c) = (0.0f64, 0.0f64);
    for (hv, ht) in vib_user.iter().zip(&h_th) {
        rel_mag = rel_mag.max((hv.norm() - ht.norm()).abs() / ht.norm());
        rel_c = rel_c.max((hv - ht).norm() / ht.norm());
    }
    {
        let mut s = String::new();
        for h in &vib_user {
            writeln!(s, "{:?}", h.norm()).unwrap();
        }
        std::fs::write(results.join("frf_vib.txt"), s).unwrap();
    }

    // Direct: cost of one evaluation from two probe runs over a band below the first
    // natural frequency (exactly `points` evaluations: no clustered points, no peaks).
    let nat = node_values(
        // natural frequencies in range, ascending
        Some(&{
            let out =
                driver::run_source("frf200.vib", &src_modal, None, &driver::Options::default());
            out.runs[0]
                .quantities
                .get("natural_frequency")
                .unwrap()
                .clone()
        }),
        "natural_frequency",
    );
    let w1 = nat[0];
    let probe_to = FRF_FROM + 0.5 * (w1 - FRF_FROM);
    let (p1, p2) = (4usize, 24usize);
    let probe = |p: usize| {
        let src = frf_source(Some((FRF_FROM, probe_to, p, Some("direct"))));
        let mut ts = Vec::new();
        let mut last = None;
        for _ in 0..3 {
            let f = run_frf(&src);
            ts.push(f.time);
            last = Some(f);
        }
        let f = last.unwrap();
        assert!(f.method.starts_with("direct"), "{}", f.method);
        assert_eq!(f.omegas.len(), p, "probe grid");
        assert_eq!(f.peaks, 0, "probe peaks");
        median(ts).as_secs_f64()
    };
    let (tp1, tp2) = (probe(p1), probe(p2));
    let per_eval = (tp2 - tp1) / (p2 - p1) as f64;
    let fixed = (tp1 - p1 as f64 * per_eval).max(0.0);
    let estimate = |evals: usize| fixed + evals as f64 * per_eval;
    let est_full = estimate(modal.evals);
    let mode = std::env::var("VIB_BENCH_DIRECT").unwrap_or_default();
    // (points, measured run, scaled/estimated total at 2000 points, how)
    let direct: (usize, Option<FrfRun>, f64, String) = if mode == "skip" {
        (
            FRF_POINTS,
            None,
            est_full,
            "estimate only (VIB_BENCH_DIRECT=skip)".into(),
        )
    } else if (est_full <= DIRECT_CAP_S && mode != "200") || mode == "full" {
        let f = run_frf(&frf_source(Some((
            FRF_FROM,
            FRF_TO,
            FRF_POINTS,
            Some("direct"),
        ))));
        let t = f.time.as_secs_f64();
        (FRF_POINTS, Some(f), t, "measured, one run".into())
    } else {
        // points = 200: the clustered points and the peak refinements do not shrink with
        // the user's points, so predict its cost first.
        let src200 = frf_source(Some((FRF_FROM, FRF_TO, 200, Some("direct"))));
        let modal200 = run_frf(&frf_source(Some((FRF_FROM, FRF_TO, 200, None))));
        let est200 = estimate(modal200.evals);
        if est200 <= DIRECT_CAP_S || mode == "200" {
            let f = run_frf(&src200);
            let t = f.time.as_secs_f64();
            let scaled = t + (modal.evals as f64 - f.evals as f64) * per_eval;
            (
                200,
                Some(f),
                scaled,
                "one run at points = 200, scaled by the evaluation count".into(),
            )
        } else {
            (
                200,
                None,
                est_full,
                format!(
                    "estimate only: even points = 200 would take ~{est200:.0} s \
                     ({} evaluations); VIB_BENCH_DIRECT=200 or full forces a run",
                    modal200.evals
                ),
            )
        }
    };

    let nf = modal.omegas.len();
    println!(
        "   vib's grid: {FRF_POINTS} user points + clustered points around the {} natural \
         frequencies in range = {nf} frequencies; {} peaks refined; ~{} evaluations of H(w) in all",
        nat.len(),
        modal.peaks,
        modal.evals
    );
    println!("   modal: {}", modal.method);
    println!(
        "   cross-check at the {FRF_POINTS} user frequencies vs an independent tridiagonal (Thomas) \
         solve: max rel diff |H| {rel_mag:.1e}, complex H {rel_c:.1e} (Thomas: {:.2} ms for {FRF_POINTS})",
        ms(t_thomas)
    );
    println!(
        "   direct: {:.2} ms per evaluation (probe), fixed {:.1} ms; {}",
        per_eval * 1e3,
        fixed * 1e3,
        direct.3
    );
    println!(
        "   {:<40} {:>10} {:>11} {:>12}",
        "case", "vib s", "frequencies", "us per freq"
    );
    println!(
        "   {:<40} {:>10.4} {:>11} {:>12}",
        "parse+eval+build+assemble (no analysis)",
        t_front.as_secs_f64(),
        "-",
        "-"
    );
    let tm = t_modal.as_secs_f64();
    println!(
        "   {:<40} {:>10.4} {:>11} {:>12.2}",
        format!("run_source frf modal, median of {r}"),
        tm,
        nf,
        tm / nf as f64 * 1e6
    );
    if let Some(f) = &direct.1 {
        let t = f.time.as_secs_f64();
        println!(
            "   {:<40} {:>10.3} {:>11} {:>12.1}",
            format!("run_source frf direct, points = {}", direct.0),
            t,
            f.omegas.len(),
            t / f.omegas.len() as f64 * 1e6
        );
    }
    if direct.0 != FRF_POINTS || direct.1.is_none() {
        println!(
            "   {:<40} {:>10.1} {:>11} {:>12.1}",
            if direct.1.is_some() {
                "run_source frf direct, 2000 (scaled)"
            } else {
                "run_source frf direct, 2000 (estimate)"
            },
            direct.2,
            nf,
            direct.2 / nf as f64 * 1e6
        );
    }
    println!(
        "   parse+assemble share of the modal run: {:.1} %",
        100.0 * t_front.as_secs_f64() / tm
    );
    let goal = "FRF of a 200-DOF chain at 2,000 frequencies: faster than both scipy routes, \
                by at least 5x over the banded solve";
    match (scipy_frf(scipy, "banded"), scipy_frf(scipy, "dense")) {
        (Some(b), Some(d)) => {
            println!(
                "   {:<40} {:>10} {:>12} {:>12}",
                "vib (modal, whole run_source) vs", "scipy s", "scipy/vib", ""
            );
            println!(
                "   {:<40} {:>10.4} {:>12.2}",
                "scipy solve_banded per frequency",
                b,
                b / tm
            );
            println!(
                "   {:<40} {:>10.4} {:>12.2}",
                "numpy.linalg.solve (dense) per frequency",
                d,
                d / tm
            );
            let pass = b / tm >= FRF_GOAL_X && d / tm > 1.0;
            println!(
                "   goal: {goal} -> {} (banded/vib {:.2}x, dense/vib {:.2}x)",
                if pass { "PASS" } else { "MISS" },
                b / tm,
                d / tm
            );
            if let Some(x) = scipy.as_ref().and_then(|j| j.get("frf200")) {
                for key in [
                    "max_rel_diff_banded_vs_dense",
                    "max_rel_diff_banded_vs_vib",
                    "max_rel_diff_dense_vs_vib",
                ] {
                    if let Some(v) = x.get(key).and_then(|v| v.as_f64()) {
                        println!("   scipy {key}: {v:.1e}");
                    }
                }
            }
        }
        _ => println!(
            "   goal: {goal} -> - (no frf200 entry in {} yet: run `bash benches/run_scipy.sh`, \
             then this bench again)",
            scipy_path.display()
        ),
    }
    println!(
        "   wrote frf_K.txt, frf_M.txt, frf_C.txt, frf_w.txt, frf_vib.txt to {}",
        results.display()
    );
}

// ---- e. time integration (transient) ---------------------------------------------------

const TR3_STEP: f64 = 1e-4;
const TR3_UNTIL: f64 = 100.0;
const TR3_GOAL_S: f64 = 0.1;
const TR3_TIMES: [f64; 3] = [1.0, 10.0, 100.0];
const TRN: usize = 2000;
const TRN_STEP: f64 = 1e-3;
const TRN_UNTIL: f64 = 10.0;

/// The part-e 3-DOF chain: masses 1, 2, 1.5 kg; springs 1000, 2000, 1500 N/m; a 5 N*s/m
/// damper from ground to m1; 10 sin(7 t) N on m3; x1(0) = 1 mm.
fn tr3_source(method: &str, times: bool) -> String {
    let times = if times {
        ", times = [1 s, 10 s, 100 s]"
    } else {
        ""
    };
    format!(
        "mass m1 = 1 kg\n\
         mass m2 = 2 kg\n\
         mass m3 = 1.5 kg\n\
         spring k1 = 1000 N/m between ground and m1\n\
         spring k2 = 2000 N/m between m1 and m2\n\
         spring k3 = 1500 N/m between m2 and m3\n\
         damper c1 = 5 N*s/m between ground and m1\n\
         force F = harmonic(amplitude = 10 N, frequency = 7 rad/s) on m3\n\
         initial m1 {{ displacement = 1 mm }}\n\
         analysis transient {{ until = {TR3_UNTIL} s, step = {TR3_STEP:e} s, method = {method}{times} }}\n"
    )
}

/// The part-e 2,000-DOF chain (varied as in part b, same seed as its n = 2000), Rayleigh
/// damping, a 1 N step on the last mass; `until` seconds at step 1e-3 s.
fn trn_source(method: Option<&str>, until: f64) -> String {
    let mut extra = format!(
        "damping {{ alpha = {FRF_ALPHA} 1/s, beta = {FRF_BETA} s }}\n\
         force F = step(amplitude = 1 N) on m{TRN}"
    );
    if let Some(method) = method {
        write!(
            extra,
            "\nanalysis transient {{ until = {until} s, step = {TRN_STEP} s, method = {method}, \
             times = [{until} s] }}"
        )
        .unwrap();
    }
    chain_source(TRN, true, Some(&extra))
}

struct TrRun {
    time: Duration,
    steps: usize,
    method: String,
    /// Sampled displacements (one vector per requested time, in coordinate order).
    x: Vec<Vec<f64>>,
}

fn run_transient(name: &str, source: &str) -> TrRun {
    let t0 = Instant::now();
    let out = driver::run_source(name, source, None, &driver::Options::default());
    let time = t0.elapsed();
    assert_eq!(
        out.stop,
        Stop::Done,
        "run_source failed with {} errors",
        out.errors()
    );
    let run = &out.runs[0];
    let (steps, method) = match run.result::<vib::analysis::time::transient::TransientResult>() {
        Some(r) => (r.steps, r.method.word().to_string()),
        None => panic!("not a transient output"),
    };
    let x = match run.quantities.get("displacement") {
        Some(Node::List { items, .. }) => items
            .iter()
            .map(|it| node_values(Some(it), "displacement sample"))
            .collect(),
        _ => panic!("displacement: missing or not a list"),
    };
    std::hint::black_box(&out.runs);
    TrRun {
        time,
        steps,
        method,
        x,
    }
}

fn dense_rows(a: &Mat<f64>) -> serde_json::Value {
    serde_json::Value::from(
        (0..a.nrows())
            .map(|i| (0..a.ncols()).map(|j| a[(i, j)]).collect::<Vec<f64>>())
            .collect::<Vec<_>>(),
    )
}

fn scipy_tr(json: &Option<serde_json::Value>, entry: &str, route: &str) -> Option<(f64, bool)> {
    let r = json.as_ref()?.get(entry)?.get(route)?;
    let over = r.get("over_cap").and_then(|v| v.as_bool()).unwrap_or(false);
    Some((r.get("time_s")?.as_f64()?, over))
}

fn cap_s() -> f64 {
    std::env::var("VIB_BENCH_TRANSIENT_CAP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600.0)
}

/// A 2,000-DOF result: measured (one run) or estimated from the 10^2 and 10^3 probes.
#[derive(Clone)]
struct BigRun {
    method: String,
    t100: f64,
    t1000: f64,
    per_step: f64,
    fixed: f64,
    estimate: f64,
    measured: Option<f64>,
    x_last: Option<f64>,
    how: String,
}

impl BigRun {
    fn time(&self) -> f64 {
        self.measured.unwrap_or(self.estimate)
    }
    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "method": self.method, "t100_s": self.t100, "t1000_s": self.t1000,
            "per_step_s": self.per_step, "fixed_s": self.fixed, "estimate_s": self.estimate,
            "measured_s": self.measured, "x_last_at_until": self.x_last, "how": self.how,
        })
    }
    fn from_json(v: &serde_json::Value) -> Option<BigRun> {
        Some(BigRun {
            method: v.get("method")?.as_str()?.to_string(),
            t100: v.get("t100_s")?.as_f64()?,
            t1000: v.get("t1000_s")?.as_f64()?,
            per_step: v.get("per_step_s")?.as_f64()?,
            fixed: v.get("fixed_s")?.as_f64()?,
            estimate: v.get("estimate_s")?.as_f64()?,
            measured: v.get("measured_s").and_then(|x| x.as_f64()),
            x_last: v.get("x_last_at_until").and_then(|x| x.as_f64()),
            how: v.get("how")?.as_str()?.to_string(),
        })
    }
}

fn big_run(method: &str) -> BigRun {
    let probe = |until: f64| {
        let r = run_transient("chain2000.vib", &trn_source(Some(method), until));
        assert_eq!(r.method, method);
        let want = (until / TRN_STEP).round() as usize;
        assert_eq!(r.steps, want, "steps");
        r.time.as_secs_f64()
    };
    let t100 = probe(100.0 * TRN_STEP);
    println!("   {method}: 10^2 steps {t100:.2} s");
    let t1000 = probe(1000.0 * TRN_STEP);
    let per_step = (t1000 - t100) / 900.0;
    let fixed = (t100 - 100.0 * per_step).max(0.0);
    let estimate = fixed + 1e4 * per_step;
    println!(
        "   {method}: 10^3 steps {t1000:.2} s -> {:.1} ms per step, fixed {fixed:.1} s, \
         10^4 steps ~{estimate:.0} s",
        per_step * 1e3
    );
    let cap = cap_s();
    let mut b = BigRun {
        method: method.into(),
        t100,
        t1000,
        per_step,
        fixed,
        estimate,
        measured: None,
        x_last: None,
        how: String::new(),
    };
    if estimate <= cap {
        let r = run_transient("chain2000.vib", &trn_source(Some(method), TRN_UNTIL));
        assert_eq!(r.steps, 10_000);
        b.measured = Some(r.time.as_secs_f64());
        // The per-step cost from the 10^2 and 10^4 step runs (the fixed cost dominates).
        b.per_step = (r.time.as_secs_f64() - t100) / 9900.0;
        b.fixed = (t100 - 100.0 * b.per_step).max(0.0);
        b.x_last = r.x.last().and_then(|x| x.last().copied());
        b.how = "measured, one run".into();
    } else {
        b.how = format!("estimate from the 10^2 and 10^3 step runs (over the {cap:.0} s cap)");
    }
    b
}

fn part_e(results: &Path, scipy_path: &Path, scipy: &Option<serde_json::Value>) {
    println!(
        "e. time integration: analysis transient through driver::run_source (whole run, no files)"
    );
    // -- 3-DOF, 10^6 steps.
    let src_front = tr3_source("exact", true).replace("analysis transient", "# analysis transient");
    let a = front(&src_front);
    assert_eq!(a.dofs.len(), 3);
    let (m3, c3, k3) = (a.m.to_dense(), a.c.to_dense(), a.k.to_dense());
    let r = reps(3);
    let mut rows3 = Vec::new();
    let mut xs = serde_json::Map::new();
    for method in ["exact", "newmark"] {
        let src = tr3_source(method, true);
        let mut times = Vec::new();
        let mut last = run_transient("tr3.vib", &src); // warm-up
        for _ in 0..r {
            last = run_transient("tr3.vib", &src);
            times.push(last.time);
        }
        assert_eq!(last.method, method);
        assert_eq!(last.steps, 1_000_000, "steps of the 3-DOF run");
        assert_eq!(last.x.len(), 3, "samples at 1, 10, 100 s");
        xs.insert(method.into(), serde_json::Value::from(last.x.clone()));
        rows3.push((method, median(times), last));
    }
    let tr3 = serde_json::json!({
        "M": dense_rows(&m3), "C": dense_rows(&c3), "K": dense_rows(&k3),
        "force_on": 2, "amplitude": 10.0, "omega": 7.0,
        "x0": [1e-3, 0.0, 0.0], "v0": [0.0, 0.0, 0.0],
        "step": TR3_STEP, "until": TR3_UNTIL, "times": TR3_TIMES, "vib_x": xs,
    });
    std::fs::write(
        results.join("transient3.json"),
        serde_json::to_string_pretty(&tr3).unwrap(),
    )
    .unwrap();
    // Front share.
    let t_front = {
        let mut ts = Vec::new();
        for _ in 0..5 {
            let t0 = Instant::now();
            let out = driver::run_source("tr3.vib", &src_front, None, &driver::Options::default());
            ts.push(t0.elapsed());
            assert_eq!(out.stop, Stop::Done);
        }
        median(ts)
    };
    let d = rows3[0].2.x[2]
        .iter()
        .zip(&rows3[1].2.x[2])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!(
        "   3-DOF chain, h = {TR3_STEP:e} s to {TR3_UNTIL} s = 10^6 steps; median of {r} after a warm-up; \
         parse..assemble {:.3} ms; |x_exact - x_newmark| at 100 s: {d:.1e} m",
        ms(t_front)
    );
    println!(
        "   {:<28} {:>10} {:>14} {:>12} {:>12}",
        "case", "vib s", "steps/s", "scipy s", "scipy/vib"
    );
    let lsim3 = scipy_tr(scipy, "transient3", "lsim");
    let rk3 = scipy_tr(scipy, "transient3", "rk45");
    for (method, t, _) in &rows3 {
        let s = t.as_secs_f64();
        println!(
            "   {:<28} {:>10.4} {:>14.3e} {:>12} {:>12}",
            format!("run_source {method}"),
            s,
            1e6 / s,
            "",
            ""
        );
    }
    for (name, v) in [
        ("scipy lsim (FOH, 10^6 steps)", lsim3),
        ("scipy solve_ivp RK45", rk3),
    ] {
        if let Some((sp, over)) = v {
            let fastest = rows3
                .iter()
                .map(|(_, t, _)| t.as_secs_f64())
                .fold(f64::INFINITY, f64::min);
            println!(
                "   {:<28} {:>10} {:>14} {:>12.4} {:>12.1}{}",
                name,
                "",
                "",
                sp,
                sp / fastest,
                if over { "  (over the cap)" } else { "" }
            );
        }
    }
    for (method, t, _) in &rows3 {
        let s = t.as_secs_f64();
        let vs = match (lsim3, rk3) {
            (Some((l, _)), Some((k, _))) => {
                format!(
                    "; faster than lsim ({:.1}x) and RK45 ({:.1}x): {}",
                    l / s,
                    k / s,
                    if s < l && s < k { "PASS" } else { "MISS" }
                )
            }
            _ => "; vs scipy: - (no transient3 in scipy.json yet)".into(),
        };
        println!(
            "   goal {method}: 10^6 steps under {TR3_GOAL_S} s -> {} ({s:.3} s, {:.1}x the goal){vs}",
            if s < TR3_GOAL_S { "PASS" } else { "MISS" },
            s / TR3_GOAL_S
        );
    }
    if let Some(x) = scipy.as_ref().and_then(|j| j.get("transient3")) {
        for key in [
            "max_rel_diff_lsim_vs_vib_exact",
            "max_rel_diff_lsim_vs_vib_newmark",
            "max_rel_diff_rk45_vs_vib_exact",
            "max_rel_diff_rk45_vs_lsim",
        ] {
            if let Some(v) = x.get(key).and_then(|v| v.as_f64()) {
                println!("   scipy {key}: {v:.1e}");
            }
        }
    }

    // -- 2,000-DOF chain, 10^4 steps.
    let mode = std::env::var("VIB_BENCH_E_BIG").unwrap_or_default();
    if mode == "skip" {
        println!("   2,000-DOF chain skipped (VIB_BENCH_E_BIG=skip)");
        return;
    }
    let a = front(&trn_source(None, TRN_UNTIL));
    assert_eq!(a.dofs.len(), TRN);
    let kt = tridiagonal(&a.k.to_dense(), "K");
    let mt = tridiagonal(&a.m.to_dense(), "M");
    let ct = tridiagonal(&a.c.to_dense(), "C");
    write_tridiagonal(&results.join("tr2000_K.txt"), &kt.0, &kt.1);
    write_tridiagonal(&results.join("tr2000_M.txt"), &mt.0, &mt.1);
    write_tridiagonal(&results.join("tr2000_C.txt"), &ct.0, &ct.1);
    let cache_path = results.join("vib_transient2000.json");
    let cached: Option<serde_json::Value> = std::fs::read_to_string(&cache_path)
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    let mut bigs = Vec::new();
    for method in ["exact", "newmark"] {
        let reuse = (mode == "cached")
            .then(|| cached.as_ref()?.get(method).and_then(BigRun::from_json))
            .flatten();
        let b = match reuse {
            Some(mut b) => {
                b.how = format!(
                    "{} (VIB_BENCH_E_BIG=cached: from {})",
                    b.how,
                    cache_path.display()
                );
                b
            }
            None => big_run(method),
        };
        bigs.push(b);
    }
    if mode != "cached" {
        let mut j = serde_json::Map::new();
        for b in &bigs {
            j.insert(b.method.clone(), b.json());
        }
        std::fs::write(&cache_path, serde_json::to_string_pretty(&j).unwrap()).unwrap();
    }
    println!(
        "   2,000-DOF chain (varied as in b, Rayleigh alpha = {FRF_ALPHA} 1/s, beta = {FRF_BETA} s, \
         1 N step on m{TRN}), h = {TRN_STEP} s to {TRN_UNTIL} s = 10^4 steps"
    );
    println!(
        "   {:<22} {:>10} {:>10} {:>12} {:>10} {:>12}  how",
        "case", "10^2 s", "10^3 s", "ms per step", "fixed s", "10^4 s"
    );
    for b in &bigs {
        println!(
            "   {:<22} {:>10.2} {:>10.2} {:>12.2} {:>10.2} {:>12.1}  {}",
            format!("run_source {}", b.method),
            b.t100,
            b.t1000,
            b.per_step * 1e3,
            b.fixed,
            b.time(),
            b.how
        );
    }
    let routes = [
        ("lsim", "scipy lsim (FOH, 10^4 steps)"),
        ("rk45", "scipy solve_ivp RK45"),
        ("bdf", "scipy solve_ivp BDF"),
    ];
    let mut sc = Vec::new();
    for (key, name) in routes {
        if let Some((sp, over)) = scipy_tr(scipy, "transient2000", key) {
            println!(
                "   {:<40} {:>10.1} s{}",
                name,
                sp,
                if over {
                    " (over the cap: at least this)"
                } else {
                    ""
                }
            );
            sc.push((key, sp, over));
        }
    }
    if let Some(x) = scipy
        .as_ref()
        .and_then(|j| j.get("transient2000"))
        .and_then(|e| e.get("x_last_at_until"))
    {
        println!("   scipy x_last at {TRN_UNTIL} s: {x}");
    }
    for b in &bigs {
        if let Some(x) = b.x_last {
            println!("   vib {} x_last at {TRN_UNTIL} s: {x:e}", b.method);
        }
    }
    for b in &bigs {
        let t = b.time();
        let verdict = if sc.is_empty() {
            "- (no transient2000 in scipy.json yet)".to_string()
        } else {
            // A scipy route over the cap took at least its recorded time.
            let beaten = sc.iter().all(|(_, sp, _)| t < *sp);
            let ratios: Vec<String> = sc
                .iter()
                .map(|(k, sp, over)| {
                    format!("{k}/vib {}{:.2}x", if *over { ">=" } else { "" }, sp / t)
                })
                .collect();
            format!(
                "{}{} ({})",
                if beaten { "PASS" } else { "MISS" },
                if b.measured.is_none() {
                    " (vib estimated)"
                } else {
                    ""
                },
                ratios.join(", ")
            )
        };
        println!(
            "   goal {}: 10^4 steps of the 2,000-DOF chain faster than scipy -> {verdict}",
            b.method
        );
    }
    println!(
        "   wrote transient3.json, tr2000_K/M/C.txt, vib_transient2000.json to {}; scipy: {}",
        results.display(),
        scipy_path.display()
    );
}
