//! Classical fourth-order Runge–Kutta (Kutta 1901; Butcher, *Numerical Methods for Ordinary
//! Differential Equations*, 2nd ed., 2008, table 232): the tableau, used by the CPU driver and
//! written into the WGSL driver from here, and the stability region that bounds the step.

/// Stage offsets c_i (fractions of a step).
pub const C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
/// Weights b_i.
pub const B: [f64; 4] = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];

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

/// Largest h with |R(hλ)| ≤ 1 along the ray of λ = re + j·im (re ≤ 0); on the negative real
/// axis |λ|h ≤ 2.785.
pub fn step_limit_along(re: f64, im: f64) -> f64 {
    let mag = (re * re + im * im).sqrt();
    if mag == 0.0 || !mag.is_finite() {
        return if mag == 0.0 { f64::INFINITY } else { 0.0 };
    }
    // Walk out along the ray to the first unstable point, then bisect the boundary.
    let mut lo = 0.0;
    let mut hi = 0.0;
    let step = 0.01 / mag;
    for i in 1..=400 {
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
    fn real_axis_limit_is_2_785_and_imaginary_2_sqrt_2() {
        let h = step_limit_along(-1.0, 0.0);
        assert!((h - 2.785293563).abs() < 1e-6, "{h}");
        let h = step_limit_along(0.0, -1.0);
        assert!((h - 2.0 * 2f64.sqrt()).abs() < 1e-6, "{h}");
    }

    #[test]
    fn tableau_is_consistent() {
        assert!((B.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert_eq!(C[0], 0.0);
        assert_eq!(B[0], B[3]);
        assert_eq!(B[1], B[2]);
    }
}
