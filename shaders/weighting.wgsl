// The ISO 2631-1 W_k frequency weighting as an analogue filter in the state (twin of
// src/model/weighting.rs, where the standard's constants are cited): four second-order sections
// (high pass 0.4 Hz, low pass 100 Hz, transition 12.5 Hz, upward step 2.37/3.35 Hz) in scaled
// coordinates p = ω²x, q = ωẋ: ṗ = ωq, q̇ = ω(u − q/Q − p).

const WK_TWO_PI: f32 = 6.283185307179586;
const WK_OMEGA: vec4<f32> = vec4<f32>(WK_TWO_PI * 0.4, WK_TWO_PI * 100.0, WK_TWO_PI * 12.5, WK_TWO_PI * 3.35);
// 1/Q of the sections: 1/Q₁ = 1/Q₂ = √2, 1/Q₄, 1/Q₆.
const WK_INV_Q: vec4<f32> = vec4<f32>(1.4142135623730951, 1.4142135623730951, 1.0 / 0.63, 1.0 / 0.91);
// ω₄/ω₃, (ω₅/ω₆)², ω₅/(ω₆Q₅), 1/Q₆.
const WK_TRANSITION: f32 = 12.5 / 12.5;
const WK_STEP_RATIO: f32 = (2.37 / 3.35) * (2.37 / 3.35);
const WK_STEP_Q: f32 = 2.37 / (3.35 * 0.91);
const WK_INV_Q6: f32 = 1.0 / 0.91;

// p₁…p₄ and q₁…q₄.
struct Wk {
    p: vec4<f32>,
    q: vec4<f32>,
}

fn wk_zero() -> Wk {
    return Wk(vec4<f32>(0.0), vec4<f32>(0.0));
}

fn wk_axpy(a: Wk, h: f32, b: Wk) -> Wk {
    return Wk(a.p + h * b.p, a.q + h * b.q);
}

// The filter's update needs no compensation: its states are scaled (p = ω²x, q = ωẋ) so that
// each step changes them by about ω·dt of their size, ≥ 2π·0.4 Hz · 10⁻⁵ s = 2.5·10⁻⁵ at the
// smallest step in use, far above f32's 6·10⁻⁸; and the sections forget rounding within their
// time constants (the GPU parity tests hold the weighted metrics to the f64 reference).
fn wk_add(a: Wk, b: Wk) -> Wk {
    return Wk(a.p + b.p, a.q + b.q);
}

fn wk_scale(a: Wk, h: f32) -> Wk {
    return Wk(h * a.p, h * a.q);
}

fn wk_finite(w: Wk) -> bool {
    return finite4(w.p) && finite4(w.q);
}

fn wk_load(at: u32) -> Wk {
    return Wk(
        vec4<f32>(states[at], states[at + 1u], states[at + 2u], states[at + 3u]),
        vec4<f32>(states[at + 4u], states[at + 5u], states[at + 6u], states[at + 7u]),
    );
}

fn wk_store(at: u32, w: Wk) {
    states[at] = w.p.x;
    states[at + 1u] = w.p.y;
    states[at + 2u] = w.p.z;
    states[at + 3u] = w.p.w;
    states[at + 4u] = w.q.x;
    states[at + 5u] = w.q.y;
    states[at + 6u] = w.q.z;
    states[at + 7u] = w.q.w;
}

// transition_output of weighting.rs: p₃ + (ω₄/ω₃) q₃.
fn wk_transition_output(w: Wk) -> f32 {
    return w.p.z + WK_TRANSITION * w.q.z;
}

// wk_rates of weighting.rs: each section's input is the acceleration u, then the previous
// section's output.
fn wk_rates(w: Wk, u: f32) -> Wk {
    let high_pass = u - w.q.x * WK_INV_Q.x - w.p.x;
    let inputs = vec4<f32>(u, high_pass, w.p.y, wk_transition_output(w));
    return Wk(WK_OMEGA * w.q, WK_OMEGA * (inputs - w.q * WK_INV_Q - w.p));
}

// wk_output of weighting.rs: the weighted acceleration, from the state alone.
fn wk_output(w: Wk) -> f32 {
    let u4 = wk_transition_output(w);
    return (u4 - w.q.w * WK_INV_Q6 - w.p.w) + WK_STEP_Q * w.q.w + WK_STEP_RATIO * w.p.w;
}
