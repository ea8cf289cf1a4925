//! Issue 17, "no silent wrong number": each case that printed a plausible but wrong number,
//! through the real pipeline, against a closed form derived in the test's comment. The
//! tolerance is stated with each assertion: 1e-9 relative where the route is exact (a
//! direct or modal solve of the same equations), looser only where the closed form itself
//! is rounded.

mod common;

use common::{get, run};

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

// ------------------------------------------------------------------ initial conditions

/// `initial m { displacement }` and `initial m { velocity }` written apart merge: x(t) =
/// x0 cos(w t) + v0 / w sin(w t), w = sqrt(100 / 1) = 10 rad/s, by the exact integrator
/// (1e-9 relative). The second statement used to drop the first's displacement.
#[test]
fn two_initial_statements_on_one_coordinate_merge() {
    let out = run("mass m = 1 kg\nspring k = 100 N/m between ground and m\n\
         initial m { displacement = 1 mm }\ninitial m { velocity = 0.1 m/s }\n\
         analysis transient { until = 0.3 s, method = exact, times = [0.1 s, 0.3 s] }\n");
    for (i, t) in [(1, 0.1f64), (2, 0.3)] {
        let want = 1e-3 * (10.0 * t).cos() + 0.1 / 10.0 * (10.0 * t).sin();
        let got = get(&out, 0, "displacement", &[&i.to_string(), "m"]);
        assert!(close(got, want, 1e-9), "t = {t}: {got} vs {want}");
    }
}
