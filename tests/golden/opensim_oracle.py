#!/usr/bin/env python3
"""OpenSim 4.6 as the oracle for dynid's `.osim` reader and its function-based joints.

Writes, for each model given, `<out>/<model stem>.json`:
  - `samples`: random states (independent coordinates within their range around the default, random speeds and
    accelerations; coupled coordinates set through their coupler's function and its derivatives; locked ones at
    their default, at rest), each with every body's transform in ground (position, m; rotation matrix, row-major)
    the root joint's residual generalized forces from OpenSim's InverseDynamicsSolver (forces disabled, no
    external loads: what the ground must supply) and every coordinate's generalized force (constraints ignored, as
    the solver does), by coordinate name, and each coupled coordinate's slope dq_dependent/dq_independent;
  - `gravity` (ground frame).
and `<out>/functions.json`: OpenSim's calcValue and first/second calcDerivative of SimmSpline,
PiecewiseLinearFunction, PolynomialFunction, LinearFunction and MultiplierFunction on points inside and outside
their knots.

Usage: python opensim_oracle.py [--seed N] OUT_DIR MODEL.osim [MODEL.osim ...]   (pip install opensim==4.6 numpy)

A second mode, `python opensim_oracle.py --residuals MODEL.osim MOTION.json`, prints OpenSim's own root residuals
(InverseDynamicsSolver with the measured total wrench applied to the root body; forces disabled) per root
coordinate as JSON `{"rms": {...}, "max": {...}}`. MOTION.json: `{"samples": [{"q": {...}, "u": {...}, "udot":
{...}, "wrench": [fx, fy, fz, mx, my, mz]}]}`, independent coordinates by name (rad, m), the ground-on-body
wrench in ground axes with moments about the ground origin.
"""

import json
import math
import os
import random
import sys

import opensim as osim


def fn_jet(f, x):
    v = osim.Vector(1, x)
    d1 = f.calcDerivative(osim.StdVectorInt([0]), v)
    d2 = f.calcDerivative(osim.StdVectorInt([0, 0]), v)
    return [f.calcValue(v), d1, d2]


def functions(out):
    rng = random.Random(7)
    cases = []
    xs = [-1.2, -0.5, 0.1, 0.4, 1.3, 2.0]
    ys = [0.3, -0.2, 0.5, 0.45, -0.1, 0.8]
    for n in (2, 3, 4, 6):
        x, y = xs[:n], ys[:n]
        points = [x[0] - 0.7, x[0], x[-1], x[-1] + 0.5] + [rng.uniform(x[0], x[-1]) for _ in range(12)] + x
        s = osim.SimmSpline()
        for a, b in zip(x, y):
            s.addPoint(a, b)
        cases.append({"type": "SimmSpline", "x": x, "y": y, "points": points, "jets": [fn_jet(s, t) for t in points]})
        p = osim.PiecewiseLinearFunction()
        for a, b in zip(x, y):
            p.addPoint(a, b)
        cases.append(
            {"type": "PiecewiseLinearFunction", "x": x, "y": y, "points": points, "jets": [fn_jet(p, t) for t in points]}
        )
        # The multiplier adopts its function: Python must not free it.
        inner = s.clone()
        inner.thisown = False
        m = osim.MultiplierFunction(inner, -1.7)
        cases.append(
            {"type": "MultiplierFunction", "scale": -1.7, "x": x, "y": y, "points": points,
             "jets": [fn_jet(m, t) for t in points]}
        )
    points = [rng.uniform(-2, 2) for _ in range(10)]
    c = [0.3, -1.1, 0.25, 2.0]
    poly = osim.PolynomialFunction(osim.Vector(c))
    cases.append({"type": "PolynomialFunction", "coefficients": c, "points": points,
                  "jets": [fn_jet(poly, t) for t in points]})
    lin = osim.LinearFunction(-0.4, 0.9)
    cases.append({"type": "LinearFunction", "coefficients": [-0.4, 0.9], "points": points,
                  "jets": [fn_jet(lin, t) for t in points]})
    with open(os.path.join(out, "functions.json"), "w") as fh:
        json.dump({"opensim": osim.__version__, "cases": cases}, fh, indent=1)


def couplers(model):
    out = {}
    cs = model.getConstraintSet()
    for i in range(cs.getSize()):
        c = osim.CoordinateCouplerConstraint.safeDownCast(cs.get(i))
        if c is None or not c.get_isEnforced():
            continue
        names = c.getIndependentCoordinateNames()
        out[c.getDependentCoordinateName()] = (names.get(0), c.getFunction(), osim.PropertyHelper.getValueDouble(c.getPropertyByName("scale_factor")))
    return out


def mobility_order(model, state):
    """Coordinate names in the order of the state's u (InverseDynamicsSolver's), found by setting one speed at
    a time (the multibody-tree-order list is not usable from Python)."""
    coords = model.getCoordinateSet()
    n = state.getNU()
    order = [None] * n
    for i in range(coords.getSize()):
        for k in range(coords.getSize()):
            coords.get(k).setSpeedValue(state, 0.0)
        coords.get(i).setSpeedValue(state, 1.0)
        u = state.getU()
        hits = [k for k in range(n) if u.get(k) != 0.0]
        assert len(hits) == 1, hits
        order[hits[0]] = coords.get(i).getName()
    assert None not in order
    return order


def load_without_forces(path):
    """The model with every force disabled (muscles would otherwise act), its initial state and u order."""
    model = osim.Model(path)
    for i in range(model.getForceSet().getSize()):
        model.getForceSet().get(i).set_appliesForce(False)
    state = model.initSystem()
    return model, state, mobility_order(model, state)


def root_joint(model):
    """The first joint whose parent is ground (the first joint when none is), and its coordinate names."""
    root = model.getJointSet().get(0)
    for j in range(model.getJointSet().getSize()):
        jj = model.getJointSet().get(j)
        if jj.getParentFrame().findBaseFrame().getName() == "ground":
            root = jj
            break
    return root, [root.get_coordinates(k).getName() for k in range(root.numCoordinates())]


def set_state(model, state, order, q, u, ud):
    """Sets every coordinate's value and speed, realizes velocities, and returns udot in u order."""
    coords = model.getCoordinateSet()
    for name, value in q.items():
        coords.get(name).setValue(state, value, False)
        coords.get(name).setSpeedValue(state, u[name])
    model.realizeVelocity(state)
    udot = osim.Vector(len(order), 0.0)
    for k, name in enumerate(order):
        udot.set(k, ud[name])
    return udot


def sample_states(path, out, samples, seed):
    model, state, order = load_without_forces(path)
    rng = random.Random(seed)
    coupled = couplers(model)
    coords = model.getCoordinateSet()
    root, root_coords = root_joint(model)
    records = []
    for _ in range(samples):
        q, u, ud = {}, {}, {}
        for i in range(coords.getSize()):
            c = coords.get(i)
            name = c.getName()
            if name in coupled:
                continue
            if c.get_locked():
                q[name], u[name], ud[name] = c.get_default_value(), 0.0, 0.0
                continue
            lo, hi = c.getRangeMin(), c.getRangeMax()
            d = c.get_default_value()
            span = 0.6 if c.getMotionType() != 2 else 0.3  # 2: translational
            lo, hi = max(lo, d - span), min(hi, d + span)
            q[name] = rng.uniform(lo, hi) if hi > lo else d
            u[name] = rng.uniform(-2.0, 2.0)
            ud[name] = rng.uniform(-8.0, 8.0)
        # Coupled coordinates through their functions (chains resolved in dependency order).
        pending = dict(coupled)
        coupling = {}
        while pending:
            for dep, (ind, f, scale) in list(pending.items()):
                if ind in q:
                    v, d1, d2 = fn_jet(f, q[ind])
                    q[dep] = scale * v
                    u[dep] = scale * d1 * u[ind]
                    ud[dep] = scale * (d2 * u[ind] ** 2 + d1 * ud[ind])
                    coupling[dep] = {"independent": ind, "slope": scale * d1}
                    del pending[dep]
        udot = set_state(model, state, order, q, u, ud)
        solver = osim.InverseDynamicsSolver(model)
        tau = solver.solve(state, udot)
        bodies = {}
        for b in range(model.getBodySet().getSize()):
            body = model.getBodySet().get(b)
            x = body.getTransformInGround(state)
            p = x.p()
            r = x.R()
            vel = body.getVelocityInGround(state)
            bodies[body.getName()] = {
                "p": [p.get(0), p.get(1), p.get(2)],
                "R": [r.get(i, k) for i in range(3) for k in range(3)],
                "omega": [vel.get(0).get(k) for k in range(3)],
                "v": [vel.get(1).get(k) for k in range(3)],
            }
        records.append(
            {
                "q": q,
                "u": u,
                "udot": ud,
                "bodies": bodies,
                "root_residuals": {name: tau.get(order.index(name)) for name in root_coords},
                "generalized_forces": {name: tau.get(k) for k, name in enumerate(order)},
                "coupling": coupling,
            }
        )
    g = model.getGravity()
    stem = os.path.splitext(os.path.basename(path))[0]
    with open(os.path.join(out, stem + ".json"), "w") as fh:
        json.dump(
            {
                "opensim": osim.__version__,
                "model": os.path.basename(path),
                "root_joint": root.getName(),
                "gravity": [g.get(0), g.get(1), g.get(2)],
                "samples": records,
            },
            fh,
            indent=1,
        )


def residuals(path, motion_path):
    model, state, order = load_without_forces(path)
    coupled = couplers(model)
    coords = model.getCoordinateSet()
    root, root_coords = root_joint(model)
    root_body = root.getChildFrame().findBaseFrame()
    body_index = osim.PhysicalFrame.safeDownCast(root_body).getMobilizedBodyIndex()
    with open(motion_path) as fh:
        samples = json.load(fh)["samples"]
    sq = {c: 0.0 for c in root_coords}
    mx = {c: 0.0 for c in root_coords}
    for sample in samples:
        q, u, ud = dict(sample["q"]), dict(sample["u"]), dict(sample["udot"])
        for dep, (ind, f, scale) in coupled.items():
            v, d1, d2 = fn_jet(f, q[ind])
            q[dep], u[dep] = scale * v, scale * d1 * u[ind]
            ud[dep] = scale * (d2 * u[ind] ** 2 + d1 * ud[ind])
        for i in range(coords.getSize()):
            c = coords.get(i)
            if c.getName() not in q:
                q[c.getName()], u[c.getName()], ud[c.getName()] = c.get_default_value(), 0.0, 0.0
        udot = set_state(model, state, order, q, u, ud)
        w = sample["wrench"]
        p = root_body.getPositionInGround(state)
        f = osim.Vec3(w[0], w[1], w[2])
        # The moment about the root body's origin: m_O - p x f.
        m = osim.Vec3(
            w[3] - (p.get(1) * w[2] - p.get(2) * w[1]),
            w[4] - (p.get(2) * w[0] - p.get(0) * w[2]),
            w[5] - (p.get(0) * w[1] - p.get(1) * w[0]),
        )
        nb = model.getBodySet().getSize() + 1
        zero = osim.SpatialVec(osim.Vec3(0), osim.Vec3(0))
        body_forces = osim.VectorOfSpatialVec(nb, zero)
        body_forces.set(body_index, osim.SpatialVec(m, f))
        no_forces = osim.VectorOfSpatialVec(nb, zero)
        mobility = osim.Vector(len(order), 0.0)
        rest = osim.Vector(len(order), 0.0)
        solver = osim.InverseDynamicsSolver(model)
        # The solver's 2-argument form includes gravity; its 4-argument form takes the applied forces instead of
        # the model's: the plates' share is the difference of two 4-argument solves at rest acceleration.
        tau = solver.solve(state, udot)
        with_plates = solver.solve(state, rest, mobility, body_forces)
        without = solver.solve(state, rest, mobility, no_forces)
        for name in root_coords:
            k = order.index(name)
            r = tau.get(k) + with_plates.get(k) - without.get(k)
            sq[name] += r * r
            mx[name] = max(mx[name], abs(r))
    n = max(len(samples), 1)
    print(json.dumps({"rms": {c: math.sqrt(sq[c] / n) for c in root_coords}, "max": mx}))


def main():
    args = sys.argv[1:]
    if args and args[0] == "--residuals":
        osim.Logger.setLevelString("error")
        residuals(args[1], args[2])
        return
    seed = 100
    if "--seed" in args:
        i = args.index("--seed")
        seed = int(args[i + 1])
        del args[i : i + 2]
    out = args[0]
    os.makedirs(out, exist_ok=True)
    osim.Logger.setLevelString("error")
    functions(out)
    for k, path in enumerate(args[1:]):
        sample_states(path, out, samples=4, seed=seed + k)


if __name__ == "__main__":
    main()
