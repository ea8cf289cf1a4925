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
//!
//! Every figure is the median of several repetitions (wall clock, std::time::Instant).
//! `VIB_BENCH_REPS=N` overrides the repetition counts (useful for a quick look);
//! `VIB_BENCH_ONLY=a` runs part a only (for profiling it, e.g. under `perf record`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use faer::Mat;
use vib::analysis::linalg::generalized_symmetric;
use vib::assembly::{self, Assembled};
use vib::driver::{self, Stop};
use vib::eval::{self, EvalOptions};
use vib::model;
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

fn opts() -> EvalOptions {
    EvalOptions {
        base_dir: None,
        overrides_from: None,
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
        match scipy_median(&scipy, *n) {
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
