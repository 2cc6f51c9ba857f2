//! The seven-DOF ride model of the whole car (eqs. 4–6, Table 1 "Seven-DOF vehicle model
//! parameters", docs/model.md §7): body bounce, pitch and roll, two independent front wheels and a
//! rigid rear axle, assembled as the matrices of eq. 4, with its linear right-hand side, a passive
//! RK4 integrator, the undamped modes and the steady-state response to a sine road.
//!
//! # Coordinates and signs
//! Axes as ISO 8855: x forward, y to the left, z up; rotations are right-handed about them.
//! Hence **positive pitch θ is nose down** (a rotation about +y takes +x towards −z) and
//! **positive roll φ is left side up** (a rotation about +x takes +y towards +z); the rear axle's
//! roll φ_ax has the same sign as the body's. All displacements are from static equilibrium, so
//! gravity does not appear (docs/model.md §1).
//!
//! Generalised coordinates, q ∈ ℝ⁷ (the `Q_*` indices):
//! `[z, θ, φ, z_fl, z_fr, z_ax, φ_ax]` = body bounce at the CG (m), body pitch (rad), body roll
//! (rad), front-left and front-right wheel bounce (m), rear-axle bounce at its centre (m) and
//! rear-axle roll (rad).
//!
//! Corners are always in the order fl, fr, rl, rr (index 0..3, the `FL`…`RR` constants). The
//! vertical displacements z = P q ∈ ℝ⁸ (eqs. 5, 6), small angles, with h = track/2:
//!
//! ```text
//! z1 = z − aθ + hφ   (body, front left)      z5 = z_fl
//! z2 = z − aθ − hφ   (body, front right)     z6 = z_fr
//! z3 = z + bθ + hφ   (body, rear left)       z7 = z_ax + hφ_ax   (axle, left end)
//! z4 = z + bθ − hφ   (body, rear right)      z8 = z_ax − hφ_ax   (axle, right end)
//! ```
//!
//! The working space (suspension extension) of corner i is z_i − z_{i+4}; the rear right one,
//! where the paper's friction damper sits, is z4 − z8 (docs/model.md §7).
//!
//! # The sign of eq. 4's right-hand side
//! The paper prints M q̈ + PᵀCP q̇ + PᵀKP q + F_d = −PᵀK₀z₀ − PᵀC₀ż₀ without giving K₀ or C₀.
//! With the physical K₀ (the tyre stiffnesses k_t, ≥ 0, between contact point i+4 and road
//! input i) that minus sign would push the wheels *down* when the road rises. The quarter-car
//! limit fixes it: eq. 1 reads M₂ẍ₂ = … − k_t(x₂ − z₀), i.e. +k_t z₀ on the right. So here K₀, C₀
//! hold +k_t, +c_t and the right-hand side is **+PᵀK₀z₀ + PᵀC₀ż₀** (the paper's form holds if its
//! K₀, C₀ are the negatives of these). The friction term is written on the right as well:
//!
//! ```text
//! M q̈ + PᵀCP q̇ + PᵀKP q = PᵀK₀z₀ + PᵀC₀ż₀ + G F,     G = Pᵀ [I₄; −I₄]  (corner_force_map)
//! ```
//!
//! with F ∈ ℝ⁴ the force pair at each corner, positive pushing the body corner up and the wheel
//! down: the F_f of docs/model.md §2.1 ("on the sprung mass"), so the paper's F_d = −G F.

use nalgebra::{Complex, SMatrix, SVector, SymmetricEigen, Vector4};
use std::f64::consts::PI;

/// Number of generalised coordinates.
pub const N_Q: usize = 7;
/// Number of vertical displacements z (eq. 5): four body corners, four contact points.
pub const N_Z: usize = 8;
/// Number of corners (and road inputs).
pub const N_CORNERS: usize = 4;

/// Index of body bounce z (m, at the CG) in q.
pub const Q_BOUNCE: usize = 0;
/// Index of body pitch θ (rad, positive nose down) in q.
pub const Q_PITCH: usize = 1;
/// Index of body roll φ (rad, positive left side up) in q.
pub const Q_ROLL: usize = 2;
/// Index of the front-left wheel bounce (m) in q.
pub const Q_WHEEL_FL: usize = 3;
/// Index of the front-right wheel bounce (m) in q.
pub const Q_WHEEL_FR: usize = 4;
/// Index of the rear-axle bounce (m, at its centre) in q.
pub const Q_AXLE: usize = 5;
/// Index of the rear-axle roll φ_ax (rad, positive left end up) in q.
pub const Q_AXLE_ROLL: usize = 6;

/// Front-left corner: the index in every per-corner array (fl, fr, rl, rr).
pub const FL: usize = 0;
/// Front-right corner index.
pub const FR: usize = 1;
/// Rear-left corner index.
pub const RL: usize = 2;
/// Rear-right corner index: where the paper's friction damper sits.
pub const RR: usize = 3;

/// A vector of generalised coordinates (or their rates), see the module doc.
pub type Coords = SVector<f64, N_Q>;

/// Parameters of the seven-DOF car (Table 1, "Seven-DOF vehicle model parameters").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullCarParams {
    /// Sprung (body) mass m, kg. Default 1020.
    pub body_mass: f64,
    /// Mass of each front wheel m₁, kg. Default 14.17.
    pub wheel_mass: f64,
    /// Mass of the rigid rear axle m₂, kg. Default 30.
    pub axle_mass: f64,
    /// Body pitch moment of inertia J_α about the CG, kg·m². Default 1859.
    pub pitch_inertia: f64,
    /// Body roll moment of inertia J_β about the CG, kg·m². Default 471.
    pub roll_inertia: f64,
    /// Rear-axle roll moment of inertia about its centre, kg·m². Default 5.343 (that of a uniform
    /// 30 kg bar of the track's length, m₂E²/12).
    pub axle_roll_inertia: f64,
    /// Spring rate k₁ of each front suspension, N/m. Default 22000.
    pub front_spring_rate: f64,
    /// Spring rate k₂ of each rear suspension, N/m. Default 19000.
    pub rear_spring_rate: f64,
    /// Viscous damper c at each corner that has no friction damper, N·s/m. Default 800 (the
    /// text's best fit to the measured car is 400).
    pub damper_coefficient: f64,
    /// Tyre stiffness k₀ (every wheel), N/m. Default 143000.
    pub tyre_stiffness: f64,
    /// Tyre damping c₀ (every wheel), N·s/m. Default 20.
    pub tyre_damping: f64,
    /// Distance a from the CG forward to the front axle, m. Default 1.025.
    pub cg_to_front_axle: f64,
    /// Distance b from the CG back to the rear axle, m. Default 3.204. With `cg_to_front_axle`
    /// this is a 4.23 m wheelbase, implausible for the small saloon of the paper's tests (and it
    /// puts 76 % of the static load on the front axle); kept as Table 1 gives it (docs/model.md §7).
    pub cg_to_rear_axle: f64,
    /// Track E of both axles (the paper's "axle length"), m. Default 1.462.
    pub track: f64,
}

impl Default for FullCarParams {
    fn default() -> Self {
        Self {
            body_mass: 1020.0,
            wheel_mass: 14.17,
            axle_mass: 30.0,
            pitch_inertia: 1859.0,
            roll_inertia: 471.0,
            axle_roll_inertia: 5.343,
            front_spring_rate: 22000.0,
            rear_spring_rate: 19000.0,
            damper_coefficient: 800.0,
            tyre_stiffness: 143000.0,
            tyre_damping: 20.0,
            cg_to_front_axle: 1.025,
            cg_to_rear_axle: 3.204,
            track: 1.462,
        }
    }
}

/// The matrices of eq. 4 (in the sign convention of the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Matrices {
    /// Mass matrix M (diagonal: kg, kg·m²).
    pub m: SMatrix<f64, 7, 7>,
    /// z = P q (eq. 6): displacements of the body corners and contact points.
    pub p: SMatrix<f64, 8, 7>,
    /// Stiffness between the z's (N/m): suspension springs between z_i and z_{i+4}, tyres from
    /// z_{i+4} to ground.
    pub k: SMatrix<f64, 8, 8>,
    /// Damping between the z's (N·s/m): viscous dampers where there is no friction damper, and
    /// the tyre damping.
    pub c: SMatrix<f64, 8, 8>,
    /// Road stiffness coupling K₀ (N/m): +k_t from road input i to contact point i+4.
    pub k0: SMatrix<f64, 8, 4>,
    /// Road damping coupling C₀ (N·s/m): +c_t from road input i to contact point i+4.
    pub c0: SMatrix<f64, 8, 4>,
}

/// Builds the matrices of eq. 4. `friction_corners[i] = true` puts a friction damper at corner
/// i in place of its viscous damper (the paper's car: only `RR`).
pub fn assemble(p: &FullCarParams, friction_corners: [bool; 4]) -> Matrices {
    let h = 0.5 * p.track;
    let m = SMatrix::<f64, 7, 7>::from_diagonal(&Coords::from([
        p.body_mass,
        p.pitch_inertia,
        p.roll_inertia,
        p.wheel_mass,
        p.wheel_mass,
        p.axle_mass,
        p.axle_roll_inertia,
    ]));
    // Body corners (eq. 6, small angles): z_i = z − x_i θ + y_i φ at (x_i, y_i) from the CG.
    let corner_x = [
        p.cg_to_front_axle,
        p.cg_to_front_axle,
        -p.cg_to_rear_axle,
        -p.cg_to_rear_axle,
    ];
    let corner_y = [h, -h, h, -h];
    let mut pm = SMatrix::<f64, 8, 7>::zeros();
    for i in 0..N_CORNERS {
        pm[(i, Q_BOUNCE)] = 1.0;
        pm[(i, Q_PITCH)] = -corner_x[i];
        pm[(i, Q_ROLL)] = corner_y[i];
    }
    // Contact points: the two front wheels, the two ends of the rigid rear axle.
    pm[(4 + FL, Q_WHEEL_FL)] = 1.0;
    pm[(4 + FR, Q_WHEEL_FR)] = 1.0;
    pm[(4 + RL, Q_AXLE)] = 1.0;
    pm[(4 + RL, Q_AXLE_ROLL)] = h;
    pm[(4 + RR, Q_AXLE)] = 1.0;
    pm[(4 + RR, Q_AXLE_ROLL)] = -h;

    let spring = [
        p.front_spring_rate,
        p.front_spring_rate,
        p.rear_spring_rate,
        p.rear_spring_rate,
    ];
    let mut k = SMatrix::<f64, 8, 8>::zeros();
    let mut c = SMatrix::<f64, 8, 8>::zeros();
    let mut k0 = SMatrix::<f64, 8, 4>::zeros();
    let mut c0 = SMatrix::<f64, 8, 4>::zeros();
    for i in 0..N_CORNERS {
        let w = i + 4;
        let damper = if friction_corners[i] {
            0.0
        } else {
            p.damper_coefficient
        };
        // An element of rate s between z_i and z_w adds s·[[1, −1], [−1, 1]] on (i, w).
        k[(i, i)] += spring[i];
        k[(i, w)] -= spring[i];
        k[(w, i)] -= spring[i];
        k[(w, w)] += spring[i];
        c[(i, i)] += damper;
        c[(i, w)] -= damper;
        c[(w, i)] -= damper;
        c[(w, w)] += damper;
        // The tyre between z_w and the road z0_i: k_t z_w on the left, k_t z0_i on the right.
        k[(w, w)] += p.tyre_stiffness;
        c[(w, w)] += p.tyre_damping;
        k0[(w, i)] = p.tyre_stiffness;
        c0[(w, i)] = p.tyre_damping;
    }
    Matrices {
        m,
        p: pm,
        k,
        c,
        k0,
        c0,
    }
}

impl Matrices {
    /// G = Pᵀ[I₄; −I₄]: how a force pair F_i between body corner i and contact point i (positive
    /// pushing the body corner up and the wheel down) enters the generalised forces,
    /// M q̈ = … + G F (N → N and N·m).
    pub fn corner_force_map(&self) -> SMatrix<f64, 7, 4> {
        let mut d = SMatrix::<f64, 8, 4>::zeros();
        for i in 0..N_CORNERS {
            d[(i, i)] = 1.0;
            d[(i + 4, i)] = -1.0;
        }
        self.p.transpose() * d
    }

    /// M⁻¹, the second argument of [`rhs`]. Panics if M is singular (a zero mass or inertia).
    pub fn mass_inverse(&self) -> SMatrix<f64, 7, 7> {
        self.m
            .try_inverse()
            .expect("the mass matrix must be invertible (every mass and inertia > 0)")
    }

    /// Generalised stiffness PᵀKP (eq. 4).
    pub fn stiffness(&self) -> SMatrix<f64, 7, 7> {
        self.p.transpose() * self.k * self.p
    }

    /// Generalised damping PᵀCP (eq. 4).
    pub fn damping(&self) -> SMatrix<f64, 7, 7> {
        self.p.transpose() * self.c * self.p
    }

    /// Working space z_i − z_{i+4} of each corner (m, positive = extension), fl, fr, rl, rr.
    pub fn working_space(&self, q: &Coords) -> [f64; 4] {
        let z = self.p * q;
        [z[0] - z[4], z[1] - z[5], z[2] - z[6], z[3] - z[7]]
    }
}

/// Right-hand side of eq. 4 as a first-order system: returns (q̇, q̈) with
/// q̈ = M⁻¹ Pᵀ (−K P q − C P q̇ + K₀ z₀ + C₀ ż₀ + [I₄; −I₄] F). `z0`, `z0d` are the road
/// displacement (m) and velocity (m/s) under each wheel, `corner_forces` the force pairs F (N) of
/// [`Matrices::corner_force_map`]; `minv` is [`Matrices::mass_inverse`].
pub fn rhs(
    mats: &Matrices,
    minv: &SMatrix<f64, 7, 7>,
    q: &Coords,
    qd: &Coords,
    z0: [f64; 4],
    z0d: [f64; 4],
    corner_forces: [f64; 4],
) -> (Coords, Coords) {
    let z = mats.p * q;
    let zd = mats.p * qd;
    // Forces on the eight points z (N), then generalised forces Pᵀ(·) by virtual work.
    let mut f =
        mats.k0 * Vector4::from(z0) + mats.c0 * Vector4::from(z0d) - mats.k * z - mats.c * zd;
    for i in 0..N_CORNERS {
        f[i] += corner_forces[i];
        f[i + 4] -= corner_forces[i];
    }
    let qdd = minv * mats.p.tr_mul(&f);
    (*qd, qdd)
}

/// The road under the four wheels at one instant: displacement (m) and velocity (m/s), fl, fr,
/// rl, rr.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RoadInput {
    pub z0: [f64; 4],
    pub z0d: [f64; 4],
}

/// Classical RK4 tableau (Butcher 1964): stage offsets c_i and weights b_i.
const RK4_C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
const RK4_B: [f64; 4] = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];

/// Integrates the passive car (no corner forces) with fixed-step classical RK4 from (q0, qd0)
/// over round(duration/dt) steps. `road(t)` gives the four road inputs at time t; it is called
/// at every stage time t = (k + c_s)·dt from the integer step k (never an accumulated float).
/// `record(t_k, q, q̈)` is called at every step boundary t_k = k·dt before the step from it
/// (k = 0 … n−1), with q̈ from the right-hand side at that state. Returns the final (q, q̇).
pub fn simulate_road(
    mats: &Matrices,
    q0: &Coords,
    qd0: &Coords,
    dt: f64,
    duration: f64,
    mut road: impl FnMut(f64) -> RoadInput,
    mut record: impl FnMut(f64, &Coords, &Coords),
) -> (Coords, Coords) {
    let minv = mats.mass_inverse();
    let n_steps = (duration / dt).round() as u64;
    let (mut q, mut qd) = (*q0, *qd0);
    for k in 0..n_steps {
        let mut slopes = [(Coords::zeros(), Coords::zeros()); 4];
        for s in 0..4 {
            let (sq, sqd) = if s == 0 {
                (q, qd)
            } else {
                let (dq, dqd) = slopes[s - 1];
                (q + dq * (dt * RK4_C[s]), qd + dqd * (dt * RK4_C[s]))
            };
            let t = (k as f64 + RK4_C[s]) * dt;
            let r = road(t);
            slopes[s] = rhs(mats, &minv, &sq, &sqd, r.z0, r.z0d, [0.0; 4]);
            if s == 0 {
                record(t, &q, &slopes[0].1);
            }
        }
        for s in 0..4 {
            q += slopes[s].0 * (dt * RK4_B[s]);
            qd += slopes[s].1 * (dt * RK4_B[s]);
        }
    }
    (q, qd)
}

/// [`simulate_road`] from rest with a sine road z₀ = amplitude · sin(2π frequency t) (m, Hz)
/// under wheel `wheel` (0..3) and the other three at 0.
pub fn simulate_sine(
    mats: &Matrices,
    wheel: usize,
    amplitude: f64,
    frequency: f64,
    dt: f64,
    duration: f64,
    record: impl FnMut(f64, &Coords, &Coords),
) -> (Coords, Coords) {
    assert!(wheel < N_CORNERS, "wheel {wheel} is not a corner (0..3)");
    let omega = 2.0 * PI * frequency;
    let road = |t: f64| {
        let mut r = RoadInput::default();
        r.z0[wheel] = amplitude * (omega * t).sin();
        r.z0d[wheel] = amplitude * omega * (omega * t).cos();
        r
    };
    let zero = Coords::zeros();
    simulate_road(mats, &zero, &zero, dt, duration, road, record)
}

/// [`simulate_road`] on a flat road (z₀ ≡ 0): the free response from (q0, qd0).
pub fn simulate_free(
    mats: &Matrices,
    q0: &Coords,
    qd0: &Coords,
    dt: f64,
    duration: f64,
    record: impl FnMut(f64, &Coords, &Coords),
) -> (Coords, Coords) {
    simulate_road(
        mats,
        q0,
        qd0,
        dt,
        duration,
        |_| RoadInput::default(),
        record,
    )
}

/// An undamped normal mode of M q̈ + PᵀKP q = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// Natural frequency, Hz.
    pub frequency: f64,
    /// Mode shape in q, mass-normalised (shapeᵀ M shape = 1), its largest entry positive.
    pub shape: Coords,
}

/// The seven undamped modes, ascending in frequency. M⁻¹PᵀKP is not symmetric, so the
/// eigenproblem is solved in the symmetric form L⁻¹ PᵀKP L⁻ᵀ with M = LLᵀ (L = M^½, M being
/// diagonal): eigenvalues ω², eigenvectors v, shapes L⁻ᵀv.
pub fn modes(mats: &Matrices) -> Vec<Mode> {
    let l = mats
        .m
        .cholesky()
        .expect("the mass matrix must be positive definite")
        .l();
    let linv = l.try_inverse().expect("a Cholesky factor is invertible");
    let a = linv * mats.stiffness() * linv.transpose();
    // Symmetrise against round-off so that SymmetricEigen sees an exactly symmetric matrix.
    let eig = SymmetricEigen::new((a + a.transpose()) * 0.5);
    let mut out: Vec<Mode> = (0..N_Q)
        .map(|j| {
            let mut shape = linv.transpose() * eig.eigenvectors.column(j);
            let imax = shape.iamax();
            if shape[imax] < 0.0 {
                shape = -shape;
            }
            Mode {
                frequency: eig.eigenvalues[j].max(0.0).sqrt() / (2.0 * PI),
                shape,
            }
        })
        .collect();
    out.sort_by(|x, y| x.frequency.total_cmp(&y.frequency));
    out
}

/// Undamped natural frequencies √eig(M⁻¹PᵀKP)/2π, Hz, ascending.
pub fn natural_frequencies(mats: &Matrices) -> Vec<f64> {
    modes(mats).into_iter().map(|m| m.frequency).collect()
}

/// Steady-state response to a unit sine road under wheel `wheel` (0..3), the others at 0, at
/// ω (rad/s): the complex amplitudes Q (per metre of road) solving
/// (−ω²M + jω PᵀCP + PᵀKP) Q = Pᵀ(K₀ + jω C₀) e_wheel, so that z₀ = sin ωt gives
/// q(t) = Im(Q e^{jωt}), i.e. amplitude |Q_i| and phase arg Q_i relative to the road. Panics if
/// the dynamic stiffness is singular (an undamped car driven exactly at a natural frequency).
pub fn steady_state(mats: &Matrices, wheel: usize, omega: f64) -> [Complex<f64>; 7] {
    assert!(wheel < N_CORNERS, "wheel {wheel} is not a corner (0..3)");
    let kq = mats.stiffness();
    let cq = mats.damping();
    let a = SMatrix::<Complex<f64>, 7, 7>::from_fn(|i, j| {
        Complex::new(
            kq[(i, j)] - omega * omega * mats.m[(i, j)],
            omega * cq[(i, j)],
        )
    });
    let pk0 = mats.p.transpose() * mats.k0;
    let pc0 = mats.p.transpose() * mats.c0;
    let b = SVector::<Complex<f64>, 7>::from_fn(|i, _| {
        Complex::new(pk0[(i, wheel)], omega * pc0[(i, wheel)])
    });
    let x = a
        .lu()
        .solve(&b)
        .expect("the dynamic stiffness is singular at this frequency");
    std::array::from_fn(|i| x[i])
}
