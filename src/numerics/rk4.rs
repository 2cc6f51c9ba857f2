//! Classical fourth-order Runge–Kutta (Kutta 1901; Butcher, *Numerical Methods for Ordinary
//! Differential Equations*, 2nd ed., 2008, table 232): the tableau, used by the CPU driver and
//! written into the WGSL driver from here, and the stability region that bounds the step.

/// Stage offsets c_i (fractions of a step).
pub const C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
/// Weights b_i.
pub const B: [f64; 4] = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];

// What the WGSL driver takes for granted, checked when the crate is built: it receives only
// C[1..4], B[0] and B[1] (wgsl_constants), weights k1 and k4 by B[0] and k2 and k3 by B[1],
// reads the frictional memory once for stages 2 and 3 (at C[1]), and its stage inputs
// (phase_word, grid_position, at_stage in road.wgsl) know only the offsets 0, ½ and 1. A tableau
// without these symmetries would be integrated wrongly on the GPU and still agree with itself
// on the CPU, so changing a coefficient must fail the build here.
const _: () = {
    assert!(
        B[0].to_bits() == B[3].to_bits(),
        "the driver weights k4 by B[0]"
    );
    assert!(
        B[1].to_bits() == B[2].to_bits(),
        "the driver weights k3 by B[1]"
    );
    assert!(
        C[0].to_bits() == 0f64.to_bits(),
        "stage 1 is at the step's start"
    );
    assert!(
        C[1].to_bits() == C[2].to_bits(),
        "stages 2 and 3 share one memory read"
    );
    assert!(
        C[1].to_bits() == 0.5f64.to_bits(),
        "the half-step offset is ½"
    );
    assert!(
        C[3].to_bits() == 1f64.to_bits(),
        "stage 4 is at the step's end"
    );
};

/// The tableau as WGSL constants, prepended to the GPU driver so that it has no copy of its own.
pub fn wgsl_constants() -> String {
    format!(
        "const RK4_C1: f32 = {:?};\nconst RK4_C2: f32 = {:?};\nconst RK4_C3: f32 = {:?};\n\
         const RK4_B0: f32 = {:?};\nconst RK4_B1: f32 = {:?};\n",
        C[1], C[2], C[3], B[0], B[1]
    )
}

/// |R(z)| for RK4's stability polynomial R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 at z = re + j·im.
fn amplification(re: f64, im: f64) -> f64 {
    let coef = [1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0];
    let (mut pr, mut pi) = (0.0, 0.0);
    for a in coef {
        let (nr, ni) = (pr * re - pi * im + a, pr * im + pi * re);
        pr = nr;
        pi = ni;
    }
    (pr * pr + pi * pi).sqrt()
}

/// Walk steps (of |hλ| = 0.01) that are stable on every ray of the closed left half-plane:
/// |hλ| ≤ 2.4, inside the nearest point of RK4's stability boundary there (2.616, at 122°;
/// the test `every_left_ray_is_stable_inside_the_start_of_the_walk` checks it on 3 600 rays).
pub const STABLE_STEPS: usize = 240;

/// The walk's grid along the ray of λ (|λ| = `mag`): its spacing and its first point.
fn walk_grid(re: f64, mag: f64) -> (f64, usize) {
    (0.01 / mag, if re <= 0.0 { STABLE_STEPS } else { 1 })
}

/// Bounds on what [`step_limit_along`] returns for λ = re + j·im, without walking: the walk
/// starts at its first grid point less one, only moves its lower end up, and stops at the 400th
/// point, so its answer lies in `[(first − 1)·step, 400·step]` as computed here with the walk's
/// own arithmetic. For the left half-plane the two are 239 and 400 grid steps, a factor 1.67:
/// a mode whose lower bound is above another mode's upper bound can never bind.
pub fn step_limit_bounds(re: f64, im: f64) -> (f64, f64) {
    let mag = (re * re + im * im).sqrt();
    if mag == 0.0 || !mag.is_finite() {
        let h = if mag == 0.0 { f64::INFINITY } else { 0.0 };
        return (h, h);
    }
    let (step, first) = walk_grid(re, mag);
    ((first - 1) as f64 * step, 400.0 * step)
}

/// Largest h with |R(hλ)| ≤ 1 along the ray of λ = re + j·im (re ≤ 0); on the negative real
/// axis |λ|h ≤ 2.785.
pub fn step_limit_along(re: f64, im: f64) -> f64 {
    let mag = (re * re + im * im).sqrt();
    if mag == 0.0 || !mag.is_finite() {
        return if mag == 0.0 { f64::INFINITY } else { 0.0 };
    }
    // Walk out along the ray to the first unstable point, then bisect the boundary. In the
    // closed left half-plane every ray is stable out to |hλ| = 2.616 (the nearest boundary
    // point, at 122°; STABLE_RADIUS keeps a margin), so the walk starts there: the same grid
    // points and the same answer, with a fifth of the evaluations. A ray into the right
    // half-plane is unstable from the start and is walked from the origin.
    let (step, first) = walk_grid(re, mag);
    let mut lo = (first - 1) as f64 * step;
    let mut hi = 0.0;
    for i in first..=400 {
        let h = i as f64 * step;
        if amplification(h * re, h * im) > 1.0 + 1e-12 {
            hi = h;
            break;
        }
        lo = h;
    }
    if hi == 0.0 {
        return lo;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mid == lo || mid == hi {
            // lo and hi are neighbouring numbers: every further halving gives one of them back
            // and changes nothing (lo stays stable, hi unstable).
            break;
        }
        if amplification(mid * re, mid * im) > 1.0 + 1e-12 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_left_ray_is_stable_inside_the_start_of_the_walk() {
        // On 3 600 rays from 90° to 270°, |R(z)| ≤ 1 at every walk point before the start
        // (|z| = 0.01 … 2.39), so starting there skips no unstable point; and the nearest
        // boundary point is at 2.616 (> 2.4).
        let mut nearest = f64::INFINITY;
        for k in 0..=3600 {
            let theta = std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / 3600.0;
            let (re, im) = (theta.cos().min(0.0), theta.sin());
            for i in 1..STABLE_STEPS {
                let r = i as f64 * 0.01;
                assert!(
                    amplification(r * re, r * im) <= 1.0 + 1e-12,
                    "unstable at |z| = {r} on the ray at {theta}"
                );
            }
            nearest = nearest.min(step_limit_along(re, im));
        }
        assert!((nearest - 2.616).abs() < 0.01, "{nearest}");
    }

    #[test]
    fn real_axis_limit_is_2_785_and_imaginary_2_sqrt_2() {
        let h = step_limit_along(-1.0, 0.0);
        assert!((h - 2.785293563).abs() < 1e-6, "{h}");
        let h = step_limit_along(0.0, -1.0);
        assert!((h - 2.0 * 2f64.sqrt()).abs() < 1e-6, "{h}");
    }

    #[test]
    fn tableau_is_consistent() {
        assert!((B.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // The symmetries the WGSL driver relies on are asserted at compile time, next to B.
    }
}
