//! Benchmark: assemble a 200-tie track (elements a quarter of the tie
//! spacing) and factorise its Newmark effective stiffness, and time one
//! solve with the factor: faer's sparse Cholesky (fill-reducing order, the
//! static solutions') and the envelope `L D L^T` in the track's order with
//! its selected inverse (the time integrator's, two solves a step), and
//! each of the envelope's substitutions alone and for two rails in one pass,
//! and the Newmark products with the mass and damping.
//!
//! Run with `cargo bench --bench track_assembly`. Prints the median of
//! repeated runs; no timing is asserted anywhere.

use std::hint::black_box;
use std::time::{Duration, Instant};
use wildtwin::model::track::{Support, TieSupport, Track, TrackSpec};
use wildtwin::numerics::envelope::Envelope;
use wildtwin::numerics::solver::{SparseCholesky, effective_stiffness};
use wildtwin::numerics::symmetric_pair::SymmetricPair;
use wildtwin::scenario::presets::builtin_site;

/// Median wall time of `f` over enough runs to fill about `budget`.
fn median(budget: Duration, mut f: impl FnMut()) -> Duration {
    f(); // warm-up
    let mut times = Vec::new();
    let start = Instant::now();
    while times.len() < 5 || (start.elapsed() < budget && times.len() < 10_000) {
        let t = Instant::now();
        f();
        times.push(t.elapsed());
    }
    times.sort();
    times[times.len() / 2]
}

/// A site's track stretched to `n` ties at its own spacing, 4 elements a span.
fn long_track(file: &str, n: usize) -> TrackSpec {
    let mut spec = builtin_site(file).expect("built-in site").track;
    let Support::Discrete {
        ties,
        elements_per_span,
        ..
    } = &mut spec.support
    else {
        unreachable!("discrete site")
    };
    let spacing = ties[1].x - ties[0].x;
    let template = ties[0].clone();
    *ties = (0..n)
        .map(|i| TieSupport {
            x: i as f64 * spacing,
            ..template.clone()
        })
        .collect();
    *elements_per_span = 4;
    spec
}

fn report(name: &str, t: Duration, per: Option<(usize, &str)>) {
    let us = t.as_secs_f64() * 1e6;
    match per {
        Some((n, unit)) => println!(
            "{name:<52} {us:>12.1} us   {:>8.2} ns/{unit}",
            us * 1e3 / n as f64
        ),
        None => println!("{name:<52} {us:>12.1} us"),
    }
}

fn main() {
    let dt = 2.0e-5; // a typical impact-analysis step (s)
    for (label, file) in [
        ("rigid ties (Table 6.1)", "table-6-1-steady-state.toml"),
        ("beam ties (CP, Table 4.2)", "cp-mountain-sub.toml"),
    ] {
        let spec = long_track(file, 200);
        let track = Track::build(spec.clone());
        let n = track.dof();
        let k_eff = effective_stiffness(&track.matrices, dt).unwrap();
        let chol = SparseCholesky::factorise(&k_eff).unwrap();
        println!(
            "\n200-tie track, {label}: {n} dof, K_eff {} non-zeros, L {} non-zeros",
            k_eff.compute_nnz(),
            chol.factor_nonzeros()
        );
        let budget = Duration::from_secs(2);
        report(
            "assemble (mesh, number, M C K, loads)",
            median(budget, || {
                black_box(Track::build(black_box(spec.clone())));
            }),
            Some((n, "dof")),
        );
        report(
            "form K_eff = K + M/(b dt^2) + g C/(b dt)",
            median(budget, || {
                black_box(effective_stiffness(&track.matrices, dt).unwrap());
            }),
            Some((n, "dof")),
        );
        report(
            "factorise K_eff (symbolic + numeric Cholesky)",
            median(budget, || {
                black_box(SparseCholesky::factorise(&k_eff).unwrap());
            }),
            Some((n, "dof")),
        );
        let mut chol = chol;
        let mut rhs = track.gravity.clone();
        report(
            "one solve with the Cholesky factor",
            median(budget, || {
                rhs.copy_from_slice(&track.gravity);
                chol.solve_in_place(black_box(&mut rhs));
            }),
            Some((n, "dof")),
        );
        let mut envelope = Envelope::factorise(&k_eff, &[]).unwrap();
        println!(
            "envelope: {} entries below the diagonal",
            envelope.envelope_size()
        );
        report(
            "factorise K_eff in its envelope (L D L^T)",
            median(budget, || {
                envelope.refactorise(black_box(&k_eff)).unwrap();
            }),
            Some((n, "dof")),
        );
        report(
            "one solve with the envelope factor (per time step: two)",
            median(budget, || {
                rhs.copy_from_slice(&track.gravity);
                envelope.solve_in_place(black_box(&mut rhs));
            }),
            Some((n, "dof")),
        );
        report(
            "its forward substitution alone (L^-1 x)",
            median(budget, || {
                rhs.copy_from_slice(&track.gravity);
                envelope.forward_substitute_whole(black_box(&mut rhs));
            }),
            Some((n, "dof")),
        );
        report(
            "its backward substitution alone (L^-T D^-1 x)",
            median(budget, || {
                rhs.copy_from_slice(&track.gravity);
                envelope.back_substitute_whole(black_box(&mut rhs));
            }),
            Some((n, "dof")),
        );
        let other = envelope.clone();
        let mut rhs2 = track.gravity.clone();
        let rows = 0..n;
        let whole = std::slice::from_ref(&rows);
        report(
            "two rails' forward substitutions in one pass",
            median(budget, || {
                rhs.copy_from_slice(&track.gravity);
                rhs2.copy_from_slice(&track.gravity);
                envelope.forward_substitute_pair(black_box(&mut rhs), &other, &mut rhs2, whole);
            }),
            Some((n, "dof")),
        );
        report(
            "two rails' backward substitutions in one pass",
            median(budget, || {
                rhs.copy_from_slice(&track.gravity);
                rhs2.copy_from_slice(&track.gravity);
                envelope.back_substitute_pair(black_box(&mut rhs), &other, &mut rhs2, whole);
            }),
            Some((n, "dof")),
        );
        let pair = SymmetricPair::new(&track.matrices.mass, &track.matrices.damping);
        let histories: Vec<[f64; 2]> = track.gravity.iter().map(|&g| [g, -g]).collect();
        let mut products = vec![[0.0; 2]; n];
        report(
            "the Newmark products M h_M and C h_C (per time step: one)",
            median(budget, || {
                pair.products(black_box(&histories), &mut products);
            }),
            Some((n, "dof")),
        );
        report(
            "the selected inverse over the whole envelope",
            median(budget, || {
                envelope.select_inverse(0..n, n);
            }),
            Some((n, "dof")),
        );
    }
}
