//! GAE(λ) against hand-solved cases and its limits (λ = 0: the TD error; λ = γ = 1: the Monte
//! Carlo return); the forward definition over several environments is checked in
//! `rl::gae`'s own tests.

use irl_deep::rl::gae::gae;

#[test]
fn hand_solved_three_steps() {
    // Step 0 → 1 → 2, γ = 0.5, λ = 0.5; truncated at step 2 with V(final obs) = 4, which the
    // caller folds into the last reward: 3 + 0.5·4 = 5.
    let (r, v) = ([1.0, 2.0, 5.0], [0.5, 1.0, 2.0]);
    let done = [false, false, true];
    let (mut a, mut ret) = ([0.0; 3], [0.0; 3]);
    gae(&r, &v, &done, &[99.0], 0.5, 0.5, &mut a, &mut ret);
    // δ = [1 + 0.5·1 − 0.5, 2 + 0.5·2 − 1, 5 − 2] = [1, 2, 3]
    // A2 = 3, A1 = 2 + 0.25·3 = 2.75, A0 = 1 + 0.25·2.75 = 1.6875
    assert_eq!(a, [1.6875, 2.75, 3.0]);
    assert_eq!(ret, [2.1875, 3.75, 5.0]);
    // Terminated instead: nothing follows the last step.
    gae(
        &[1.0, 2.0, 3.0],
        &v,
        &done,
        &[99.0],
        0.5,
        0.5,
        &mut a,
        &mut ret,
    );
    assert_eq!(a, [1.0 + 0.25 * (2.0 + 0.25), 2.0 + 0.25, 1.0]);
    // Not done at all: the rollout's last step bootstraps from `last_values`.
    gae(
        &[1.0, 2.0, 3.0],
        &v,
        &[false; 3],
        &[4.0],
        0.5,
        0.5,
        &mut a,
        &mut ret,
    );
    assert_eq!(a, [1.6875, 2.75, 3.0]);
}

#[test]
fn limits_td_error_and_monte_carlo_return() {
    let r = [1.0, 1.0, 1.0];
    let v = [0.2, 0.4, 0.6];
    let done = [false, false, true];
    let (mut a, mut ret) = ([0.0; 3], [0.0; 3]);
    gae(&r, &v, &done, &[0.0], 0.9, 0.0, &mut a, &mut ret);
    let next = [0.4, 0.6, 0.0];
    for i in 0..3 {
        let td = r[i] + 0.9 * next[i] - v[i];
        assert!((a[i] - td).abs() < 1e-15, "step {i}");
    }
    gae(&r, &v, &done, &[0.0], 1.0, 1.0, &mut a, &mut ret);
    for (x, e) in ret.iter().zip([3.0, 2.0, 1.0]) {
        assert!((x - e).abs() < 1e-14);
    }
}
