// Batch IMU inverse kinematics over time (report Algorithm 2): the GPU twin of `ik_with` in src/imu/ik.rs,
// host side in src/compute/gpu/ik.rs. One invocation per trajectory (grid-stride over trajectories), the time
// loop sequential inside it, f32 throughout.
//
// Kinematics: a serial chain of m ≤ MAX_DOF 1-DOF joints. Joint c's frame (before its motion) is
// `world_from_joint_0 = base` (per trajectory: the held joints above the chain, at the input's initial q) and
// `world_from_joint_c = world_from_body_{c-1} · pre_c` (fixed joints folded in); its motion is a rotation about
// `axis_c` (revolute) or a translation along it (prismatic); `world_from_sensor = world_from_body_{m-1} · post`
// (per trajectory: the `to` frame's placement and `to_frame_from_sensor`). The Jacobian columns are built in the
// world: revolute ω = a, v = a × (p_sensor − o_joint); prismatic ω = 0, v = a — the same columns as
// `sensor_jacobian_into` (frame Jacobian in the local frame, rotated), with the angular rows mapped into the
// sensor's axes in the default mode.
//
// Buffers (all [trajectory] indices are within the chunk, `N` = params.n_traj):
//   chain   [joint c][5] vec4: pre_c's rotation columns 0..2 and translation (w unused), then (axis_c, kind)
//           with kind 0 revolute, 1 prismatic. pre_0 is unused (the base is per trajectory).
//   header  [trajectory][11] vec4: base (3 rotation columns, translation), post (same), initial chain q
//           (2 vec4 = MAX_DOF values), (n samples as f32, exact below 2^24, 0, 0, 0).
//   targets [sample k][2][trajectory] vec4, interleaved so that neighbouring invocations read neighbouring
//           words: (target angular velocity, h_k = t[k+1] − t[k]) and (default: specific force, sensor axes;
//           report: sensor velocity, world axes; w unused).
//   out     [sample k][2m + 2][trajectory] f32: q (chain joints), q̇, σ_min and the rank (singular values above
//           the singular threshold, as f32) of the step noted at sample k.
//   holds   [trajectory][2] u32: continuity-limit holds, joint-limit holds (accumulated over dispatches).
//   state   [trajectory][7] vec4: q (2 vec4), q̇ (2 vec4), the carry (velocity, measured and model
//           accelerations), between the dispatches of one chunk.
//
// The time loop is split over dispatches of `k_start..k_end` because llvmpipe (Mesa's software Vulkan, what CI
// runs) ends every loop of an invocation once 65,535 loop iterations have run in it in total
// (LP_MAX_TGSI_LOOP_ITERATIONS); a whole trajectory's solves exceed that. On hardware one dispatch runs all.

const MAX_DOF: u32 = 8u;
// The SVD runs on the tall orientation of J (rows ≥ columns): at most 6 columns of at most 8 entries.
const COL_LEN: u32 = 8u;
const MAX_COLS: u32 = 6u;
const SWEEPS: u32 = 30u;
const EPS: f32 = 1.1920929e-7;
const HEADER: u32 = 11u;
const STATE: u32 = 7u;
const WG: u32 = 64u;

struct Params {
    n_traj: u32,
    // Padded samples per trajectory in this chunk (the targets' and outputs' sample stride).
    n_max: u32,
    m: u32,
    // 3 (angular) or 6 (linear rows 0..2, angular 3..5).
    rows: u32,
    report: u32,
    linear: u32,
    // 0 none, 1 gravity.
    correction: u32,
    // 0 constant λ, 1 adaptive.
    damping_kind: u32,
    has_vlim: u32,
    has_plim: u32,
    // This dispatch runs the steps k_start..k_end (k → k+1) of every trajectory; the state between dispatches
    // is in `state` (see `run`).
    k_start: u32,
    k_end: u32,
    vlim: f32,
    plim: f32,
    // Constant: λ. Adaptive: λ_max.
    lambda: f32,
    damp_threshold: f32,
    singular_threshold: f32,
    gain: f32,
    leak: f32,
    // ACC_MODEL_TIME_CONSTANT_S.
    tau: f32,
    gravity: vec4<f32>,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> chain: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> header: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> targets: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> out: array<f32>;
@group(0) @binding(5) var<storage, read_write> holds: array<u32>;
@group(0) @binding(6) var<storage, read_write> state: array<vec4<f32>>;

// Per-invocation state of one solve.
var<private> cfg: array<f32, MAX_DOF>;
var<private> r_ws: mat3x3<f32>;
var<private> ang: array<vec3<f32>, MAX_DOF>;
var<private> lin: array<vec3<f32>, MAX_DOF>;
var<private> jac: array<f32, 64>; // [row][column], row-major with MAX_DOF columns (rows < MAX_DOF)
var<private> xi: array<f32, 6>;
var<private> sol: array<f32, MAX_DOF>;
var<private> sol_smin: f32;
var<private> sol_rank: u32;
var<private> sol_vel: vec3<f32>;
var<private> sol_acc: vec3<f32>;
var<private> sa: array<f32, 48>; // tall matrix, [column][COL_LEN]
var<private> sv: array<f32, 36>; // right factor, [column][MAX_COLS]

fn rotation(axis: vec3<f32>, angle: f32) -> mat3x3<f32> {
    // Rodrigues: c I + s [u]× + (1 − c) u uᵀ (nalgebra's from_axis_angle, as a matrix).
    let c = cos(angle);
    let s = sin(angle);
    let u = axis;
    let k = 1.0 - c;
    return mat3x3<f32>(
        vec3<f32>(c + k * u.x * u.x, k * u.x * u.y + s * u.z, k * u.x * u.z - s * u.y),
        vec3<f32>(k * u.x * u.y - s * u.z, c + k * u.y * u.y, k * u.y * u.z + s * u.x),
        vec3<f32>(k * u.x * u.z + s * u.y, k * u.y * u.z - s * u.x, c + k * u.z * u.z),
    );
}

// Forward kinematics of `cfg` for trajectory `t`: fills r_ws, and the Jacobian columns `ang` (sensor axes, or
// world axes in report mode) and `lin` (world axes, m/s per joint unit).
fn kinematics(t: u32) {
    let hb = t * HEADER;
    var rot = mat3x3<f32>(header[hb].xyz, header[hb + 1u].xyz, header[hb + 2u].xyz);
    var pos = header[hb + 3u].xyz;
    var axes: array<vec3<f32>, MAX_DOF>;
    var origins: array<vec3<f32>, MAX_DOF>;
    var kinds: array<f32, MAX_DOF>;
    for (var c = 0u; c < params.m; c++) {
        let cb = c * 5u;
        if c > 0u {
            let pre_rot = mat3x3<f32>(chain[cb].xyz, chain[cb + 1u].xyz, chain[cb + 2u].xyz);
            pos = pos + rot * chain[cb + 3u].xyz;
            rot = rot * pre_rot;
        }
        let axis = chain[cb + 4u];
        let a_world = rot * axis.xyz;
        axes[c] = a_world;
        origins[c] = pos;
        kinds[c] = axis.w;
        if axis.w == 0.0 {
            rot = rot * rotation(axis.xyz, cfg[c]);
        } else {
            pos = pos + a_world * cfg[c];
        }
    }
    let post_rot = mat3x3<f32>(header[hb + 4u].xyz, header[hb + 5u].xyz, header[hb + 6u].xyz);
    let p_s = pos + rot * header[hb + 7u].xyz;
    r_ws = rot * post_rot;
    let r_sw = transpose(r_ws);
    for (var c = 0u; c < params.m; c++) {
        if kinds[c] == 0.0 {
            ang[c] = select(r_sw * axes[c], axes[c], params.report != 0u);
            lin[c] = cross(axes[c], p_s - origins[c]);
        } else {
            ang[c] = vec3<f32>(0.0);
            lin[c] = axes[c];
        }
    }
}

// Damped least squares q̇ = V diag(σ / (σ² + λ²)) Uᵀ ξ of jac (rows × m) as `damped_pseudo_inverse` defines it
// (one-sided Jacobi SVD; λ constant or adaptive λ_max √(1 − (σ_min/ε)²) below ε; a singular value at or below
// max(rows, m) σ_max eps counts only when damped); fills sol, sol_smin and sol_rank (σ > singular threshold).
fn damped_solve(rows: u32, m: u32) {
    // Tall orientation: A = J (rows ≥ m) or A = Jᵀ.
    let transposed = rows < m;
    let nc = select(m, rows, transposed);
    let len = select(rows, m, transposed);
    for (var c = 0u; c < nc; c++) {
        for (var r = 0u; r < len; r++) {
            sa[c * COL_LEN + r] = select(jac[r * MAX_DOF + c], jac[c * MAX_DOF + r], transposed);
        }
        for (var r = 0u; r < nc; r++) {
            sv[c * MAX_COLS + r] = select(0.0, 1.0, r == c);
        }
    }
    // dgesvj's tolerance scaled to f32; rounding can stall exact convergence, so the sweeps are capped (they
    // converge quadratically; 6 × 6 takes < 10).
    let tol = f32(len) * EPS;
    for (var sweep = 0u; sweep < SWEEPS; sweep++) {
        var rotated = false;
        for (var p = 0u; p < nc; p++) {
            for (var q = p + 1u; q < nc; q++) {
                var alpha = 0.0;
                var beta = 0.0;
                var gamma = 0.0;
                for (var r = 0u; r < len; r++) {
                    let x = sa[p * COL_LEN + r];
                    let y = sa[q * COL_LEN + r];
                    alpha += x * x;
                    beta += y * y;
                    gamma += x * y;
                }
                if gamma != 0.0 && abs(gamma) > tol * sqrt(alpha * beta) {
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                // Rust's signum(0) is 1; WGSL's sign(0) is 0.
                let sgn = select(-1.0, 1.0, zeta >= 0.0);
                var tn: f32;
                if abs(zeta) > 1.0e18 {
                    tn = 0.5 / zeta;
                } else {
                    tn = sgn / (abs(zeta) + sqrt(1.0 + zeta * zeta));
                }
                let cs = 1.0 / sqrt(1.0 + tn * tn);
                let sn = cs * tn;
                for (var r = 0u; r < len; r++) {
                    let x = sa[p * COL_LEN + r];
                    let y = sa[q * COL_LEN + r];
                    sa[p * COL_LEN + r] = cs * x - sn * y;
                    sa[q * COL_LEN + r] = sn * x + cs * y;
                }
                for (var r = 0u; r < nc; r++) {
                    let x = sv[p * MAX_COLS + r];
                    let y = sv[q * MAX_COLS + r];
                    sv[p * MAX_COLS + r] = cs * x - sn * y;
                    sv[q * MAX_COLS + r] = sn * x + cs * y;
                }
                }
            }
        }
        if !rotated {
            break;
        }
    }
    var norms: array<f32, MAX_COLS>;
    var smax = 0.0;
    var smin = 3.0e38;
    var rank = 0u;
    for (var c = 0u; c < nc; c++) {
        var s2 = 0.0;
        for (var r = 0u; r < len; r++) {
            s2 += sa[c * COL_LEN + r] * sa[c * COL_LEN + r];
        }
        norms[c] = sqrt(s2);
        smax = max(smax, norms[c]);
        smin = min(smin, norms[c]);
        if norms[c] > params.singular_threshold {
            rank += 1u;
        }
    }
    let rank_tol = f32(max(rows, m)) * smax * EPS;
    var lambda = params.lambda;
    if params.damping_kind == 1u {
        let e = params.damp_threshold;
        lambda = select(0.0, params.lambda * sqrt(max(1.0 - (smin / e) * (smin / e), 0.0)), smin < e);
    }
    for (var c = 0u; c < m; c++) {
        sol[c] = 0.0;
    }
    for (var k = 0u; k < nc; k++) {
        let s = norms[k];
        let denom = s * s + lambda * lambda;
        if denom > 0.0 && (lambda > 0.0 || s > rank_tol) {
        // Column k of A is σ_k u_k, so σ/(σ²+λ²) u_k·ξ = (a_k·ξ)/(σ²+λ²).
        if transposed {
            // J = V Σ (A/σ)ᵀ: left vectors in sv (length rows), right vectors a_k / σ_k (length m).
            var d = 0.0;
            for (var r = 0u; r < rows; r++) {
                d += sv[k * MAX_COLS + r] * xi[r];
            }
            for (var c = 0u; c < m; c++) {
                sol[c] += d / denom * sa[k * COL_LEN + c];
            }
        } else {
            var d = 0.0;
            for (var r = 0u; r < rows; r++) {
                d += sa[k * COL_LEN + r] * xi[r];
            }
            for (var c = 0u; c < m; c++) {
                sol[c] += d / denom * sv[k * MAX_COLS + c];
            }
        }
        }
    }
    sol_smin = smin;
    sol_rank = rank;
}

fn sample_target(t: u32, k: u32, j: u32) -> vec4<f32> {
    return targets[(k * 2u + j) * params.n_traj + t];
}

// `solve` of src/imu/ik.rs at `cfg` for sample k; h is the step from the previous sample; (cv, cam, cacc) the
// carry (previous velocity, measured and model accelerations of the sensor point, world axes).
fn solve(t: u32, k: u32, h: f32, cv: vec3<f32>, cam: vec3<f32>, cacc: vec3<f32>) {
    kinematics(t);
    let m = params.m;
    let linear = params.linear != 0u;
    let base = select(0u, 3u, linear);
    for (var c = 0u; c < m; c++) {
        for (var r = 0u; r < 3u; r++) {
            jac[(base + r) * MAX_DOF + c] = ang[c][r];
            if linear {
                jac[r * MAX_DOF + c] = lin[c][r];
            }
        }
    }
    var w_target = sample_target(t, k, 0u).xyz;
    let second = sample_target(t, k, 1u).xyz;
    let g = params.gravity.xyz;
    var acc_measured = vec3<f32>(0.0);
    if params.report == 0u {
        acc_measured = r_ws * second + g;
        let g2 = dot(g, g);
        if params.correction == 1u && params.gain > 0.0 && g2 > 0.0 {
            let r_sw = transpose(r_ws);
            let up_measured = second - r_sw * cacc;
            let up_model = -(r_sw * g);
            w_target += params.gain * cross(up_measured, up_model) / g2;
        }
    }
    for (var r = 0u; r < 3u; r++) {
        xi[base + r] = w_target[r];
    }
    if linear {
        var v: vec3<f32>;
        if params.report != 0u {
            v = second;
        } else if k == 0u {
            v = vec3<f32>(0.0);
        } else {
            // Trapezoid from the model's own velocity at the previous sample, leaking toward zero.
            v = cv * (1.0 - params.leak * h) + 0.5 * h * (cam + acc_measured);
        }
        for (var r = 0u; r < 3u; r++) {
            xi[r] = v[r];
        }
    }
    damped_solve(params.rows, m);
    var vel = vec3<f32>(0.0);
    for (var c = 0u; c < m; c++) {
        vel += lin[c] * sol[c];
    }
    sol_vel = vel;
    sol_acc = acc_measured;
}

fn out_index(t: u32, k: u32, comp: u32) -> u32 {
    return (k * (2u * params.m + 2u) + comp) * params.n_traj + t;
}

fn write_sample(t: u32, k: u32, q: ptr<function, array<f32, MAX_DOF>>, qd: ptr<function, array<f32, MAX_DOF>>) {
    for (var c = 0u; c < params.m; c++) {
        out[out_index(t, k, c)] = (*q)[c];
        out[out_index(t, k, params.m + c)] = (*qd)[c];
    }
}

fn note(t: u32, k: u32) {
    out[out_index(t, k, 2u * params.m)] = sol_smin;
    out[out_index(t, k, 2u * params.m + 1u)] = f32(sol_rank);
}

fn run(t: u32) {
    let m = params.m;
    let hb = t * HEADER;
    let n = u32(header[hb + 10u].x);
    var q: array<f32, MAX_DOF>;
    var qd: array<f32, MAX_DOF>;
    var next: array<f32, MAX_DOF>;
    let report = params.report != 0u;
    let vlim = params.vlim;
    let plim = params.plim;
    var cv = vec3<f32>(0.0);
    var cam = vec3<f32>(0.0);
    var cacc = vec3<f32>(0.0);
    var velocity_holds = 0u;
    var position_holds = 0u;
    let sb = t * STATE;
    if params.k_start == 0u {
        let q0a = header[hb + 8u];
        let q0b = header[hb + 9u];
        for (var c = 0u; c < MAX_DOF; c++) {
            q[c] = select(q0b[c % 4u], q0a[c % 4u], c < 4u);
            qd[c] = 0.0;
        }
        // Report: q̇(0) = 0 (Algorithm 2 line 2). Default: q̇(0) solved at q₀.
        if !report {
            cfg = q;
            solve(t, 0u, 0.0, cv, cam, cacc);
            note(t, 0u);
            for (var c = 0u; c < m; c++) {
                qd[c] = sol[c];
            }
            cv = sol_vel;
            cam = sol_acc;
        }
        write_sample(t, 0u, &q, &qd);
    } else {
        for (var c = 0u; c < MAX_DOF; c++) {
            q[c] = state[sb + c / 4u][c % 4u];
            qd[c] = state[sb + 2u + c / 4u][c % 4u];
        }
        cv = state[sb + 4u].xyz;
        cam = state[sb + 5u].xyz;
        cacc = state[sb + 6u].xyz;
        velocity_holds = holds[t * 2u];
        position_holds = holds[t * 2u + 1u];
    }
    var steps = 0u;
    for (var k = params.k_start; k + 1u < n && k < params.k_end; k++) {
        let h = sample_target(t, k, 0u).w;
        if report {
            // q̇(i+1) = J(q(i))⁺ ξ̇(i), as written.
            cfg = q;
            solve(t, k, h, cv, cam, cacc);
            note(t, k);
            next = sol;
        } else {
            // Heun: predict with q̇(k), solve at the prediction for sample k+1, average, solve again.
            for (var c = 0u; c < m; c++) {
                cfg[c] = q[c] + h * qd[c];
            }
            solve(t, k + 1u, h, cv, cam, cacc);
            for (var c = 0u; c < m; c++) {
                // The continuity limit applies to the predictor's velocity too.
                let v = select(sol[c], qd[c], params.has_vlim != 0u && abs(sol[c]) > vlim);
                cfg[c] = q[c] + 0.5 * h * (qd[c] + v);
            }
            solve(t, k + 1u, h, cv, cam, cacc);
            note(t, k + 1u);
            next = sol;
            // The model's acceleration, smoothed over tau (see ACC_MODEL_TIME_CONSTANT_S).
            let alpha = h / (params.tau + h);
            cacc = cacc + alpha * ((sol_vel - cv) / h - cacc);
            cv = sol_vel;
            cam = sol_acc;
        }
        // Continuity limit (line 11), every joint.
        for (var c = 0u; c < m; c++) {
            if params.has_vlim != 0u && abs(next[c]) > vlim {
                next[c] = qd[c];
                velocity_holds += 1u;
            }
        }
        // Trapezoid (line 16), then the joint limit (line 21).
        for (var c = 0u; c < m; c++) {
            let value = q[c] + 0.5 * h * (qd[c] + next[c]);
            if params.has_plim != 0u && abs(value) > plim {
                position_holds += 1u;
            } else {
                q[c] = value;
            }
        }
        qd = next;
        write_sample(t, k + 1u, &q, &qd);
        steps += 1u;
    }
    // A loop cut short by the adapter (llvmpipe's iteration limit, see above) leaves samples unwritten: flag it
    // in the top bit of the holds count, and the host refuses the result.
    let expected = min(params.k_end, max(n, 1u) - 1u) - min(params.k_start, max(n, 1u) - 1u);
    if steps != expected {
        velocity_holds |= 0x80000000u;
    }
    for (var c = 0u; c < MAX_DOF; c++) {
        state[sb + c / 4u][c % 4u] = q[c];
        state[sb + 2u + c / 4u][c % 4u] = qd[c];
    }
    state[sb + 4u] = vec4<f32>(cv, 0.0);
    state[sb + 5u] = vec4<f32>(cam, 0.0);
    state[sb + 6u] = vec4<f32>(cacc, 0.0);
    holds[t * 2u] = velocity_holds;
    holds[t * 2u + 1u] = position_holds;
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let stride = groups.x * WG;
    for (var t = gid.x; t < params.n_traj; t += stride) {
        run(t);
    }
}
