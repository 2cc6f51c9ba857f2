// What every module shares: the dispatch record and small helpers. The per-instance `Coeffs`
// struct is generated from its Rust twin (GpuCoeffs in src/model/coeffs.rs) and prepended, and
// so are the mode constants (CONTROL_BALANCE, ROAD_SINE, …: wgsl_mode_constants there).

// What one dispatch does: twin of `DispatchParams` (src/engine/gpu/layout.rs). Bound with a
// dynamic offset, one per dispatch.
struct DispatchParams {
    k0: u32,
    n_steps: u32,
    n_instances: u32,
    ring_len: u32,
    dt: f32,
    row_width: u32,
    // Always 1.0. Multiplying by a value the shader compiler cannot see through keeps it from
    // folding the compensated sums ((a + b) − a) − b to zero.
    one: f32,
    _pad1: u32,
}

const PI: f32 = 3.14159265358979;
const BIG: f32 = 3.0e38;

// sin(2π·x) and cos(2π·x) for a fraction of a cycle x ∈ [−½, ½] (sin_turns of phase.rs). WGSL
// bounds the error of sin and cos only for arguments in [−π, π]; 2π·½ rounds to 3.1415927 in
// f32, just above π, so the argument is clamped to PI_INSIDE (the largest f32 below π,
// generated from phase.rs). Every sin and cos of the model goes through these two.
fn sin_turns(x: f32) -> f32 {
    return sin(clamp(2.0 * PI * x, -PI_INSIDE, PI_INSIDE));
}

fn cos_turns(x: f32) -> f32 {
    return cos(clamp(2.0 * PI * x, -PI_INSIDE, PI_INSIDE));
}

// A fraction of a cycle x ∈ [0, 1] as the same angle in [−½, ½] (turns_centred of phase.rs).
fn turns_centred(x: f32) -> f32 {
    return select(x, x - 1.0, x > 0.5);
}

// Finiteness from the exponent bits: WGSL lets compilers assume floats are finite, so a
// comparison cannot be trusted to fail on NaN or inf.
fn finite4(v: vec4<f32>) -> bool {
    let exponent = vec4<u32>(0x7f800000u);
    return all((bitcast<vec4<u32>>(v) & exponent) != exponent);
}
