// Right-hand sides (eq. 1 with eqs. 2–18; the hydraulic drive alone). Twin of
// src/model/rhs.rs.

fn quarter_car_rhs(c: Coeffs, y: State, k: u32, stage: f32, noise: f32, f_n_delayed: f32) -> RhsOut {
    var dy = State(vec4<f32>(0.0), vec4<f32>(0.0), vec2<f32>(0.0));
    let road = road_input(c, k, stage, noise, y.road.x, y.road.y);
    let x = y.car.x - y.car.z;
    let xd = y.car.y - y.car.w;
    var f_f = 0.0;
    var q1 = 0.0;
    var f_demand = 0.0;
    if c.control == CONTROL_BALANCE {
        f_f = friction_force(c, f_n_delayed, xd);
        f_demand = balance_demand(c, x, xd);
        let z_cmd = valve_command(c, f_demand / c.a_p, y.hyd.w);
        let rates = hydraulic_rates(c, y.hyd.x, y.hyd.z, y.hyd.w);
        dy.hyd = vec4<f32>(y.hyd.y, spool_accel(c, z_cmd, y.hyd.x, y.hyd.y), rates.x, rates.y);
        q1 = rates.z;
    }
    let suspension = f_f - c.c * xd - c.k_s * x;
    let a1 = suspension / c.m1;
    let a2 = (-suspension - c.k_t * (y.car.z - road.x)) / c.m2;
    dy.car = vec4<f32>(y.car.y, a1, y.car.w, a2);
    dy.road = road.zw;
    let obs = Observables(a1, road.x, road.y, f_f, q1, f_demand > 0.0, 0.0);
    return RhsOut(dy, obs);
}

fn hydraulic_drive_rhs(c: Coeffs, y: State, k: u32, stage: f32) -> RhsOut {
    var dy = State(vec4<f32>(0.0), vec4<f32>(0.0), vec2<f32>(0.0));
    var p_demand = 0.0;
    var z_cmd: f32;
    if c.demand == DEMAND_PRESSURE {
        p_demand = demand_sine(c.demand_mean, c.demand_amp, c.demand_cycles_per_step, k, stage);
        z_cmd = valve_command(c, p_demand, y.hyd.w);
    } else {
        z_cmd = demand_sine(c.spool_mean, c.spool_amp, c.demand_cycles_per_step, k, stage);
    }
    let rates = hydraulic_rates(c, y.hyd.x, y.hyd.z, y.hyd.w);
    dy.hyd = vec4<f32>(y.hyd.y, spool_accel(c, z_cmd, y.hyd.x, y.hyd.y), rates.x, rates.y);
    let obs = Observables(0.0, 0.0, 0.0, 0.0, rates.z, false, p_demand);
    return RhsOut(dy, obs);
}

fn rhs(c: Coeffs, y: State, k: u32, stage: f32, noise: f32, f_n_delayed: f32) -> RhsOut {
    if c.model == MODEL_QUARTER_CAR {
        return quarter_car_rhs(c, y, k, stage, noise, f_n_delayed);
    }
    return hydraulic_drive_rhs(c, y, k, stage);
}

fn recorded_normal_force(c: Coeffs, y: State) -> f32 {
    return normal_force(c, y.hyd.z);
}
