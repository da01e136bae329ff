//! Event localisation: the first zero crossing of a scalar event function along one step.

/// Finds the first time in `(t0, t1]` where `g` falls from positive to zero or below (touchdown:
/// toe height above the terrain; liftoff: normal force above its threshold).
///
/// `g` is sampled at `samples + 1` points (so that two crossings inside one long step are not
/// missed when the function dips and comes back), then the bracket is refined with Brent's
/// method until it is narrower than `t_tol`. Returns the time at the right end of the final
/// bracket, i.e. the first time at which the event condition holds (never before the crossing).
/// A function that is already at or below zero at `t0` is not an event: the caller decides
/// what an initial violation means.
pub fn first_falling_crossing<G: FnMut(f64) -> f64>(
    mut g: G,
    t0: f64,
    t1: f64,
    g0: f64,
    samples: usize,
    t_tol: f64,
) -> Option<f64> {
    if g0.is_nan() || g0 <= 0.0 {
        return None;
    }
    let n = samples.max(1);
    let mut a = t0;
    let mut ga = g0;
    for i in 1..=n {
        let b = if i == n {
            t1
        } else {
            t0 + (t1 - t0) * i as f64 / n as f64
        };
        let gb = g(b);
        if gb <= 0.0 {
            return Some(brent(&mut g, a, b, ga, gb, t_tol));
        }
        a = b;
        ga = gb;
    }
    None
}

/// Brent's root finder on a bracket with `ga > 0 >= gb`; returns a point with `g <= 0` within
/// `tol` of the root.
fn brent<G: FnMut(f64) -> f64>(g: &mut G, a0: f64, b0: f64, ga0: f64, gb0: f64, tol: f64) -> f64 {
    // Keep (lo: g > 0, hi: g <= 0) as the bracket; use inverse quadratic / secant steps with a
    // bisection fallback, as in Brent (1973).
    let (mut lo, mut hi) = (a0, b0);
    let (mut glo, mut ghi) = (ga0, gb0);
    let mut c = lo;
    let mut gc = glo;
    let mut d = hi - lo;
    let mut e = d;
    for _ in 0..200 {
        if (hi - lo).abs() <= tol {
            break;
        }
        // Candidate from the two most recent points plus c.
        let mut s = if gc != glo && gc != ghi {
            lo * ghi * gc / ((glo - ghi) * (glo - gc))
                + hi * glo * gc / ((ghi - glo) * (ghi - gc))
                + c * glo * ghi / ((gc - glo) * (gc - ghi))
        } else {
            hi - ghi * (hi - lo) / (ghi - glo)
        };
        let mid = 0.5 * (lo + hi);
        let inside = s > lo.min(hi) && s < lo.max(hi);
        if !inside || (s - hi).abs() >= 0.5 * e.abs() {
            s = mid;
            e = hi - lo;
            d = e;
        } else {
            e = d;
            d = s - hi;
        }
        let gs = g(s);
        c = hi;
        gc = ghi;
        if gs > 0.0 {
            lo = s;
            glo = gs;
        } else {
            hi = s;
            ghi = gs;
        }
        // Guarantee progress on flat or one-sided brackets.
        if (hi - lo).abs() > tol && (s == lo || s == hi) && (gs == glo || gs == ghi) {
            let m = 0.5 * (lo + hi);
            let gm = g(m);
            if gm > 0.0 {
                lo = m;
                glo = gm;
            } else {
                hi = m;
                ghi = gm;
            }
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_sine_root_to_tolerance() {
        let t =
            first_falling_crossing(|t: f64| t.cos(), 0.0, 3.0, 1.0, 1, 1e-13).expect("crossing");
        assert!((t - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{t}");
        assert!(t.cos() <= 0.0);
    }

    #[test]
    fn finds_the_first_of_two_crossings_inside_one_step() {
        // Dips below zero in (1, 2) and again in (4, 5): endpoints alone would see no event.
        let g = |t: f64| (t - 1.0) * (t - 2.0) * (t - 4.0) * (t - 5.0) + 0.0;
        let t = first_falling_crossing(g, 0.0, 6.0, g(0.0), 12, 1e-12).expect("first");
        assert!((t - 1.0).abs() < 1e-11, "{t}");
    }

    #[test]
    fn initial_violation_is_not_an_event() {
        assert!(first_falling_crossing(|_| -1.0, 0.0, 1.0, 0.0, 4, 1e-9).is_none());
    }

    #[test]
    fn no_crossing_no_event() {
        assert!(first_falling_crossing(|t| 1.0 + t, 0.0, 1.0, 1.0, 4, 1e-9).is_none());
    }
}
