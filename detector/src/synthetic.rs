//! Synthetic channels of an ideal site, for the detector's own tests and
//! benchmarks (the simulator makes the real ones): a train of point loads
//! at constant acceleration over a row of cribs per rail. A crib reads a
//! wheel's load while the wheel is between its gauges, ramping linearly
//! over `edge_m` about each gauge (the measured edge of a shear-difference
//! circuit, smoothed by the rail's bending and the anti-alias filter), and
//! nothing outside them (the ideal shear-difference response, Dong 1994,
//! eq 2.22). The channels are volts: `F / C * S`, with seeded Gaussian
//! noise (SplitMix64 and Box-Muller) of a given load-equivalent RMS.

use crate::input::{Crib, Rail, Recording, Scale, Series};

/// An ideal site: equal cribs in a row on each rail.
#[derive(Clone, Debug)]
pub struct Site {
    pub cribs_per_rail: usize,
    /// Centre of the first crib, and the distance between crib centres (m).
    pub first_crib_m: f64,
    pub crib_spacing_m: f64,
    pub gauge_spacing_m: f64,
    pub edge_m: f64,
    pub rate_hz: f64,
    pub constant_n_per_strain: f64,
    pub volts_per_strain: f64,
    /// Load-equivalent noise RMS (N).
    pub noise_n: f64,
    pub seed: u64,
}

impl Default for Site {
    /// The CP site's layout: 8 cribs of 610 mm (24 in), gauges 279.6 mm
    /// apart, 10 kHz, 136 RE's `kappa G A` as the constant and 5250 V per
    /// strain (10 V x GF 2.1 x 0.5 x gain 500).
    fn default() -> Self {
        Site {
            cribs_per_rail: 8,
            first_crib_m: 3.9624,
            crib_spacing_m: 0.6096,
            gauge_spacing_m: 0.2796,
            edge_m: 0.03,
            rate_hz: 10_000.0,
            constant_n_per_strain: 2.371194e8,
            volts_per_strain: 5250.0,
            noise_n: 0.0,
            seed: 1,
        }
    }
}

/// A train of point loads: each axle's distance behind the first and its
/// wheels' loads (left, right).
#[derive(Clone, Debug)]
pub struct Train {
    pub axles: Vec<(f64, [f64; 2])>,
    /// The first axle's position at time zero (m), its speed then (m/s) and
    /// the train's acceleration (m/s^2).
    pub start_m: f64,
    pub speed_m_s: f64,
    pub acceleration_m_s2: f64,
}

impl Train {
    /// `cars` equal four-axle cars: trucks `truck_centres_m` apart, axles
    /// `axle_spacing_m`, each car `length_m` over couplers, every wheel
    /// `load_n`.
    pub fn cars(cars: usize, length_m: f64, truck_centres_m: f64, axle_spacing_m: f64, load_n: f64) -> Train {
        let mut axles = Vec::new();
        let overhang = 0.5 * (length_m - truck_centres_m);
        for c in 0..cars {
            let front = c as f64 * length_m;
            for t in [overhang, overhang + truck_centres_m] {
                for a in [-0.5, 0.5] {
                    axles.push((front + t + a * axle_spacing_m, [load_n; 2]));
                }
            }
        }
        let first = axles[0].0;
        for a in &mut axles {
            a.0 -= first;
        }
        Train {
            axles,
            start_m: 0.0,
            speed_m_s: 24.5872,
            acceleration_m_s2: 0.0,
        }
    }

    /// Where an axle `behind` m behind the first is at time `t`.
    fn position(&self, behind: f64, t: f64) -> f64 {
        self.start_m - behind + self.speed_m_s * t + 0.5 * self.acceleration_m_s2 * t * t
    }

    /// When that axle is at `x` (`None` if never).
    pub fn time_at(&self, behind: f64, x: f64) -> Option<f64> {
        let d = x - self.start_m + behind;
        let (v, a) = (self.speed_m_s, self.acceleration_m_s2);
        if a.abs() < 1e-12 {
            return (d / v >= 0.0).then_some(d / v);
        }
        let disc = v * v + 2.0 * a * d;
        (disc >= 0.0)
            .then(|| (-v + disc.sqrt()) / a)
            .filter(|t| *t >= 0.0)
    }
}

/// SplitMix64: a seeded stream of uniform numbers.
struct SplitMix64(u64);

impl SplitMix64 {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A standard normal number (Box-Muller).
    fn normal(&mut self) -> f64 {
        let u = 1.0 - self.unit();
        let v = self.unit();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// The ideal circuit's response to a wheel at `x` between gauges `a < b`.
fn shape(x: f64, a: f64, b: f64, edge: f64) -> f64 {
    let h = 0.5 * edge;
    ((x - (a - h)) / edge)
        .clamp(0.0, 1.0)
        .min(((b + h) - x) / edge)
        .clamp(0.0, 1.0)
}

/// The site's channels for `train` over `duration_s`.
pub fn record(site: &Site, train: &Train, duration_s: f64) -> Recording {
    let n = (duration_s * site.rate_hz).round() as usize;
    let mut rng = SplitMix64(site.seed);
    let mut cribs = Vec::new();
    for (r, rail) in Rail::BOTH.into_iter().enumerate() {
        for k in 0..site.cribs_per_rail {
            let centre = site.first_crib_m + k as f64 * site.crib_spacing_m;
            let (a, b) = (
                centre - 0.5 * site.gauge_spacing_m,
                centre + 0.5 * site.gauge_spacing_m,
            );
            let mut load = vec![0.0; n];
            for &(behind, loads) in &train.axles {
                let reach = [a - site.edge_m, b + site.edge_m];
                let (Some(t0), Some(t1)) = (train.time_at(behind, reach[0]), train.time_at(behind, reach[1]))
                else {
                    continue;
                };
                let (t0, t1) = (t0.min(t1), t0.max(t1));
                let k0 = ((t0 * site.rate_hz).floor().max(0.0) as usize).min(n);
                let k1 = ((t1 * site.rate_hz).ceil() as usize + 1).min(n);
                for (i, f) in load.iter_mut().enumerate().take(k1).skip(k0) {
                    let x = train.position(behind, i as f64 / site.rate_hz);
                    *f += loads[r] * shape(x, a, b, site.edge_m);
                }
            }
            let per_n = site.volts_per_strain / site.constant_n_per_strain;
            let values = load
                .iter()
                .map(|f| (f + site.noise_n * rng.normal()) * per_n)
                .collect();
            cribs.push(Crib {
                name: format!("C{}", k + 1),
                rail,
                gauges_m: [a, b],
                window_m: Some([a + site.edge_m, b - site.edge_m]),
                constant_n_per_strain: site.constant_n_per_strain,
                scale: Scale::Output {
                    per_unit: site.volts_per_strain,
                },
                series: Series {
                    start_s: 0.0,
                    rate_hz: site.rate_hz,
                    values,
                },
            });
        }
    }
    Recording {
        cribs,
        accelerometers: Vec::new(),
        issues: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_response_is_flat_between_the_gauges() {
        assert_eq!(shape(0.5, 0.0, 1.0, 0.1), 1.0);
        assert_eq!(shape(-0.06, 0.0, 1.0, 0.1), 0.0);
        assert!((shape(0.0, 0.0, 1.0, 0.1) - 0.5).abs() < 1e-12);
        assert!((shape(1.0, 0.0, 1.0, 0.1) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn accelerating_trains_arrive_when_they_should() {
        let mut t = Train::cars(1, 16.0, 12.0, 2.0, 1.0);
        t.acceleration_m_s2 = 2.0;
        t.speed_m_s = 10.0;
        let when = t.time_at(0.0, 11.0).unwrap();
        assert!((t.position(0.0, when) - 11.0).abs() < 1e-12);
    }
}
