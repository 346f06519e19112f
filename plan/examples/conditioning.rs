//! The conditioning study of docs/planning.md: plans for n = 1, 3, 5, 8 links (smoothness
//! `2n + 4`, minimum snap) through 2 to 20 waypoints drawn in a 4 m box, at 1 s per segment and
//! at uneven durations (0.5 to 2.5 s); per case the waypoint residual (m), the largest jump of
//! any order `1..=K` at a knot over that order's largest value along the plan, the relative
//! backward error of the double-double solve and the ratio of its largest to its smallest
//! squared Cholesky pivot (a lower bound of the condition number of the reduced Hessian). A
//! second table compares the cost derivative: minimum snap against the natural spline
//! `r = K + 1` (largest speed along the plan, largest Bernstein coefficient off the segment's
//! first point).
//!
//! Run: `cargo run --release -p quadcable-plan --example conditioning`.

use quadcable_plan::{minimum_derivative, KnotData, Piecewise};

/// A deterministic generator (a 64-bit LCG, the high 53 bits).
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

struct Case {
    positions: Vec<f64>,
    times: Vec<f64>,
}

fn case(count: usize, uneven: bool, seed: u64) -> Case {
    let mut g = Lcg(seed);
    let positions = (0..3 * count).map(|_| 4.0 * g.next() - 2.0).collect();
    let mut times = vec![0.0];
    for _ in 1..count {
        let d = if uneven { 0.5 + 2.0 * g.next() } else { 1.0 };
        times.push(times[times.len() - 1] + d);
    }
    Case { positions, times }
}

/// `(waypoint residual, continuity residual, largest |x'|, largest |b - p_s|)`.
fn residuals(p: &Piecewise, c: &Case, k: usize) -> (f64, f64, f64, f64) {
    let m = p.segments();
    let mut scale = vec![0.0f64; k + 1];
    let mut d = vec![0.0; 3 * (k + 1)];
    let mut bmax = 0.0f64;
    for s in 0..m {
        for a in 0..3 {
            for b in p.bernstein(s, a) {
                bmax = bmax.max((b - c.positions[3 * s + a]).abs());
            }
        }
        let per = 4 * p.degree();
        for i in 0..=per {
            p.segment_derivatives(s, i as f64 / per as f64, k, &mut d);
            for j in 0..=k {
                for a in 0..3 {
                    scale[j] = scale[j].max(d[3 * j + a].abs());
                }
            }
        }
    }
    let (mut way, mut cont) = (0.0f64, 0.0f64);
    let (mut l, mut r) = (vec![0.0; 3 * (k + 1)], vec![0.0; 3 * (k + 1)]);
    for knot in 0..=m {
        if knot > 0 {
            p.segment_derivatives(knot - 1, 1.0, k, &mut l);
            for (x, w) in l.iter().zip(&c.positions[3 * knot..3 * knot + 3]) {
                way = way.max((x - w).abs());
            }
        }
        if knot < m {
            p.segment_derivatives(knot, 0.0, k, &mut r);
            for (x, w) in r.iter().zip(&c.positions[3 * knot..3 * knot + 3]) {
                way = way.max((x - w).abs());
            }
        }
        if knot > 0 && knot < m {
            for j in 1..=k {
                for a in 0..3 {
                    cont = cont.max((l[3 * j + a] - r[3 * j + a]).abs() / scale[j]);
                }
            }
        }
    }
    (way, cont, scale[1], bmax)
}

fn main() {
    println!("| n | K | degree | waypoints | durations | waypoint residual [m] | continuity (orders 1..K) | backward error | pivot ratio |");
    println!("|---:|---:|---:|---:|---|---:|---:|---:|---:|");
    let mut worst = (0.0f64, 0.0f64);
    for n in [1usize, 3, 5, 8] {
        let k = 2 * n + 4;
        for count in [2usize, 3, 5, 10, 15, 20] {
            for uneven in [false, true] {
                let c = case(count, uneven, 1000 * n as u64 + count as u64);
                let data = KnotData::rest_to_rest(k, 4, 3, &c.positions);
                let s = minimum_derivative(&c.times, &data).expect("solved");
                let (way, cont, _, _) = residuals(&s.path, &c, k);
                worst = (worst.0.max(way), worst.1.max(cont));
                println!(
                    "| {n} | {k} | {} | {count} | {} | {way:.1e} | {cont:.1e} | {:.1e} | {:.1e} |",
                    2 * k + 1,
                    if uneven { "0.5..2.5 s" } else { "1 s" },
                    s.backward_error,
                    s.pivot_ratio
                );
            }
        }
    }
    println!(
        "\nworst waypoint residual {:.1e} m, worst continuity {:.1e}",
        worst.0, worst.1
    );

    println!("\n| n | waypoints | cost derivative | largest speed [m/s] | largest coefficient off p_s [m] | continuity |");
    println!("|---:|---:|---|---:|---:|---:|");
    for n in [3usize, 8] {
        let k = 2 * n + 4;
        for count in [5usize, 20] {
            for (r, label) in [(4, "4 (snap)"), (k + 1, "K + 1 (natural spline)")] {
                let c = case(count, false, 77 + count as u64);
                let data = KnotData::rest_to_rest(k, r, 3, &c.positions);
                match minimum_derivative(&c.times, &data) {
                    Ok(s) => {
                        let (_, cont, v, b) = residuals(&s.path, &c, k);
                        println!("| {n} | {count} | {label} | {v:.3} | {b:.3} | {cont:.1e} |");
                    }
                    Err(e) => println!("| {n} | {count} | {label} | ({e}) | | |"),
                }
            }
        }
    }
}
