"""Our car in MuJoCo or PyBullet, on our rock map, driven by our command (scripts/compare-baselines.sh).

A drive ends early where the chassis centre comes within the task's margin of the map's edge, as
ours does. Reads the task `cargo run --release --example engine_speed -- export DIR` wrote (DIR/map.npz,
DIR/task.json): builds the chassis box, the four prismatic suspension links (spring, damper and
travel of ours), the steering knuckles on the front corners and the four ball wheels with our
masses, drives each spawn for the task's time at the task's step with the same Ackermann
low-level controller as `pietra::sim::Car::apply`, and prints one JSON line: physics steps, wall
seconds of stepping (one thread) and of those the seconds inside the engine's step call, where
each drive ended, and the largest height error of the engine's terrain at 200 of the map's nodes
(ray casts: the terrain is where ours is).

Usage: python engine_car.py --engine mujoco|pybullet --dir DIR
"""

import argparse
import json
import math
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np


def load(d):
    z = np.load(os.path.join(d, "map.npz"))
    with open(os.path.join(d, "task.json")) as f:
        task = json.load(f)
    return z["heights"].astype(np.float64), float(z["cell_m"][0]), task


class Controller:
    """`Car::apply`: rate-limited steering split into Ackermann angles, Ackermann wheel speeds."""

    def __init__(self, v, dt):
        self.v, self.dt, self.steer = v, dt, 0.0

    def __call__(self, speed, steer_cmd):
        v = self.v
        mx = math.radians(v["max_steer_deg"])
        target = min(max(steer_cmd, -mx), mx)
        step = math.radians(v["steer_rate_deg_s"]) * self.dt
        self.steer += min(max(target - self.steer, -step), step)
        L, ht = v["wheelbase_m"], v["track_m"] / 2.0
        tan_d = math.tan(self.steer)
        s = max(speed, 0.0)
        om = s * tan_d / L
        steer_l = math.atan(L * tan_d / (L - ht * tan_d))
        steer_r = math.atan(L * tan_d / (L + ht * tan_d))
        rl, rr = s - om * ht, s + om * ht
        fl = math.copysign(math.hypot(rl, om * L), rl)
        fr = math.copysign(math.hypot(rr, om * L), rr)
        r = v["wheel_radius_m"]
        # FL, RL, RR, FR wheel rates and the FL, FR steering angles.
        return [fl / r, rl / r, rr / r, fr / r], [steer_l, steer_r]


def corners(v):
    """FL, RL, RR, FR: (forward, left) offsets and whether the corner steers."""
    lx, ly = v["wheelbase_m"] / 2.0, v["track_m"] / 2.0
    return [(lx, ly, True), (-lx, ly, False), (-lx, -ly, False), (lx, -ly, True)]


def spawn_height(h, cell, v, x, y, yaw):
    """`Car::spawn`'s chassis centre height: 3 cm above the static pose over the highest corner."""

    def ground(px, py):
        ny, nx = h.shape
        fx, fy = min(max(px / cell, 0), nx - 1.001), min(max(py / cell, 0), ny - 1.001)
        ix, iy = int(fx), int(fy)
        tx, ty = fx - ix, fy - iy
        a = h[iy, ix] * (1 - tx) + h[iy, ix + 1] * tx
        b = h[iy + 1, ix] * (1 - tx) + h[iy + 1, ix + 1] * tx
        return a * (1 - ty) + b * ty

    c, s = math.cos(yaw), math.sin(yaw)
    top = ground(x, y)
    for f, l, _ in corners(v):
        top = max(top, ground(x + f * c - l * s, y + f * s + l * c))
    return top + v["belly_clearance_m"] + v["chassis_height_m"] / 2.0 + 0.03


def link_mass(v):
    """Small suspension and knuckle links: 2 kg and 0.02 kg m^2 on the 20 kg wheel, scaled."""
    scale, radius = v["wheel_mass_kg"] / 20.0, v["wheel_radius_m"] / 0.33
    return 2.0 * scale, 0.02 * scale * radius * radius, 0.1 * scale * radius * radius


def inside(h, cell, task, p):
    """Whether the chassis centre is farther than the task's edge margin from the map's edge."""
    ny, nx = h.shape
    e = task["edge_m"]
    return e < p[0] < (nx - 1) * cell - e and e < p[1] < (ny - 1) * cell - e


def node_samples(h, n=200, seed=0):
    rng = np.random.default_rng(seed)
    ny, nx = h.shape
    return [(int(rng.integers(1, nx - 1)), int(rng.integers(1, ny - 1))) for _ in range(n)]


# ---------------------------------------------------------------------------------------------
# MuJoCo


def mujoco_xml(h, cell, task, x, y, yaw):
    v = task["vehicle"]
    ny, nx = h.shape
    lo, hi = float(h.min()), float(h.max())
    sx, sy = (nx - 1) * cell, (ny - 1) * cell
    z0 = spawn_height(h, cell, v, x, y, yaw)
    wheel_z = v["wheel_radius_m"] - (v["belly_clearance_m"] + v["chassis_height_m"] / 2.0)
    m_link, i_link, rot_damp = link_mass(v)
    k = v["suspension_stiffness_n_per_m"]
    rest = v["chassis_mass_kg"] * 9.81 / 4.0 / k
    tr = v["suspension_travel_m"]
    mu = v["friction"]
    smax = math.radians(v["max_steer_deg"]) * 1.2
    # Car geoms collide with the ground only (contype 2 / conaffinity 1 against 1 / 2); they are
    # in geom group 1, so the terrain check's rays (group 0) see the ground alone.
    car = 'group="1" contype="2" conaffinity="1" friction="{mu} 0.005 0.0001"'.format(mu=mu)
    bodies, acts = [], []
    for i, (f, l, steers) in enumerate(corners(v)):
        wheel = (
            f'<body name="wheel{i}"><joint name="spin{i}" type="hinge" axis="0 1 0" damping="{rot_damp}"/>'
            f'<geom type="sphere" size="{v["wheel_radius_m"]}" mass="{v["wheel_mass_kg"]}" {car}/></body>'
        )
        if steers:
            wheel = (
                f'<body name="knuckle{i}"><inertial pos="0 0 0" mass="{m_link}" diaginertia="{i_link} {i_link} {i_link}"/>'
                f'<joint name="steer{i}" type="hinge" axis="0 0 1" range="{-smax} {smax}" limited="true" damping="{rot_damp}"/>'
                f"{wheel}</body>"
            )
            acts.append(f'<position joint="steer{i}" kp="2000" kv="90" name="steer{i}"/>')
        bodies.append(
            f'<body name="susp{i}" pos="{f} {l} {wheel_z}">'
            f'<inertial pos="0 0 0" mass="{m_link}" diaginertia="{i_link} {i_link} {i_link}"/>'
            f'<joint name="susp{i}" type="slide" axis="0 0 -1" range="{-tr} {tr}" limited="true" '
            f'stiffness="{k}" springref="{rest}" damping="{v["suspension_damping_ns_per_m"]}"/>'
            f"{wheel}</body>"
        )
        acts.append(
            f'<velocity joint="spin{i}" kv="{v["wheel_speed_gain_nms"]}" forcelimited="true" '
            f'forcerange="{-v["max_wheel_torque_nm"]} {v["max_wheel_torque_nm"]}" name="spin{i}"/>'
        )
    half = (v["chassis_length_m"] / 2, v["chassis_width_m"] / 2, v["chassis_height_m"] / 2)
    q = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    return f"""
<mujoco>
  <option timestep="{task["dt_s"]}" integrator="implicitfast" gravity="0 0 -9.81"/>
  <asset><hfield name="terrain" nrow="{ny}" ncol="{nx}" size="{sx / 2} {sy / 2} {max(hi - lo, 1e-3)} 1"/></asset>
  <worldbody>
    <geom type="hfield" hfield="terrain" pos="{sx / 2} {sy / 2} {lo}" contype="1" conaffinity="2" friction="{mu} 0.005 0.0001"/>
    <body name="chassis" pos="{x} {y} {z0}" quat="{q[0]} {q[1]} {q[2]} {q[3]}">
      <freejoint/>
      <geom type="box" size="{half[0]} {half[1]} {half[2]}" mass="{v["chassis_mass_kg"]}" {car}/>
      {"".join(bodies)}
    </body>
  </worldbody>
  <actuator>{"".join(acts)}</actuator>
</mujoco>"""


def run_mujoco(h, cell, task):
    import mujoco

    lo, hi = float(h.min()), float(h.max())
    dt = task["dt_s"]
    steps = int(round(task["duration_s"] / dt))
    wall, engine, taken, drives, err = 0.0, 0.0, 0, [], 0.0
    for n, (x, y, yaw) in enumerate(task["spawns"]):
        m = mujoco.MjModel.from_xml_string(mujoco_xml(h, cell, task, x, y, yaw))
        # Row r of MuJoCo's elevation is y = -radius_y + r * cell: our row iy.
        m.hfield_data[:] = ((h - lo) / max(hi - lo, 1e-3)).astype(np.float32).ravel()
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        if n == 0:
            gid = np.array([-1], dtype=np.int32)
            for ix, iy in node_samples(h):
                dist = mujoco.mj_ray(m, d, np.array([ix * cell, iy * cell, hi + 5.0]), np.array([0.0, 0.0, -1.0]), np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8), 1, -1, gid)
                err = max(err, abs((hi + 5.0 - dist) - h[iy, ix]))
        ids = {a: m.actuator(a).id for a in ["spin0", "spin1", "spin2", "spin3", "steer0", "steer3"]}
        ctl = Controller(task["vehicle"], dt)
        path, last = 0.0, d.qpos[:3].copy()
        t0 = time.perf_counter()
        for i in range(steps):
            t = i * dt
            rates, angles = ctl(task["speed_mps"], math.radians(task["steer_amplitude_deg"]) * math.sin(2 * math.pi * t / task["steer_period_s"]))
            for w in range(4):
                d.ctrl[ids[f"spin{w}"]] = rates[w]
            d.ctrl[ids["steer0"]], d.ctrl[ids["steer3"]] = angles
            ts = time.perf_counter()
            mujoco.mj_step(m, d)
            engine += time.perf_counter() - ts
            p = d.qpos[:3]
            path += math.hypot(p[0] - last[0], p[1] - last[1])
            last = p.copy()
            taken += 1
            if not inside(h, cell, task, last):
                break
        wall += time.perf_counter() - t0
        drives.append({"end": [float(c) for c in last], "path_m": path, "edge": not inside(h, cell, task, last)})
    return {"engine": "mujoco", "version": mujoco.__version__, "steps": taken, "wall_s": wall, "engine_wall_s": engine, "sim_s": taken * dt, "drives": drives, "terrain_error_m": err}


# ---------------------------------------------------------------------------------------------
# PyBullet


def urdf(task):
    v = task["vehicle"]
    m_link, i_link, rot_damp = link_mass(v)
    wheel_z = v["wheel_radius_m"] - (v["belly_clearance_m"] + v["chassis_height_m"] / 2.0)
    tr = v["suspension_travel_m"]
    smax = math.radians(v["max_steer_deg"]) * 1.2
    r, mw = v["wheel_radius_m"], v["wheel_mass_kg"]
    iw = 0.4 * mw * r * r
    L, W, H, M = v["chassis_length_m"], v["chassis_width_m"], v["chassis_height_m"], v["chassis_mass_kg"]

    def inertial(mass, i):
        return f'<inertial><mass value="{mass}"/><inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>'

    box_i = (M / 12 * (W * W + H * H), M / 12 * (L * L + H * H), M / 12 * (L * L + W * W))
    parts = [
        '<robot name="car"><link name="chassis">'
        f'<inertial><mass value="{M}"/><inertia ixx="{box_i[0]}" iyy="{box_i[1]}" izz="{box_i[2]}" ixy="0" ixz="0" iyz="0"/></inertial>'
        f'<collision><geometry><box size="{L} {W} {H}"/></geometry></collision></link>'
    ]
    for i, (f, l, steers) in enumerate(corners(v)):
        parts.append(f'<link name="susp{i}">{inertial(m_link, i_link)}</link>')
        parts.append(
            f'<joint name="susp{i}" type="prismatic"><parent link="chassis"/><child link="susp{i}"/>'
            f'<origin xyz="{f} {l} {wheel_z}"/><axis xyz="0 0 -1"/><limit lower="{-tr}" upper="{tr}" effort="1e6" velocity="100"/></joint>'
        )
        hub = f"susp{i}"
        if steers:
            parts.append(f'<link name="knuckle{i}">{inertial(m_link, i_link)}</link>')
            parts.append(
                f'<joint name="steer{i}" type="revolute"><parent link="susp{i}"/><child link="knuckle{i}"/>'
                f'<axis xyz="0 0 1"/><limit lower="{-smax}" upper="{smax}" effort="1e6" velocity="100"/>'
                f'<dynamics damping="{rot_damp}"/></joint>'
            )
            hub = f"knuckle{i}"
        parts.append(
            f'<link name="wheel{i}">{inertial(mw, iw)}'
            f'<collision><geometry><sphere radius="{r}"/></geometry></collision></link>'
        )
        parts.append(
            f'<joint name="spin{i}" type="continuous"><parent link="{hub}"/><child link="wheel{i}"/>'
            f'<axis xyz="0 1 0"/><dynamics damping="{rot_damp}"/></joint>'
        )
    parts.append("</robot>")
    return "".join(parts)


def run_pybullet(h, cell, task, tmp):
    import pybullet as p

    v = task["vehicle"]
    ny, nx = h.shape
    lo, hi = float(h.min()), float(h.max())
    dt = task["dt_s"]
    steps = int(round(task["duration_s"] / dt))
    path_urdf = os.path.join(tmp, "car.urdf")
    with open(path_urdf, "w") as f:
        f.write(urdf(task))
    k, c = v["suspension_stiffness_n_per_m"], v["suspension_damping_ns_per_m"]
    rest = v["chassis_mass_kg"] * 9.81 / 4.0 / k
    wall, engine, taken, drives, err = 0.0, 0.0, 0, [], 0.0
    for n, (x, y, yaw) in enumerate(task["spawns"]):
        cid = p.connect(p.DIRECT)
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setTimeStep(dt, physicsClientId=cid)
        # Bullet's heightfield: numHeightfieldRows along x, data index iy * nx + ix (our order);
        # its origin is the centre of its bounding box.
        shape = p.createCollisionShape(
            p.GEOM_HEIGHTFIELD, meshScale=[cell, cell, 1.0], heightfieldData=h.astype(np.float32).ravel().tolist(),
            numHeightfieldRows=nx, numHeightfieldColumns=ny, physicsClientId=cid,
        )
        ground = p.createMultiBody(0, shape, basePosition=[(nx - 1) * cell / 2, (ny - 1) * cell / 2, (lo + hi) / 2], physicsClientId=cid)
        p.changeDynamics(ground, -1, lateralFriction=v["friction"], physicsClientId=cid)
        if n == 0:
            pts = node_samples(h)
            rays = p.rayTestBatch([[ix * cell, iy * cell, hi + 5] for ix, iy in pts], [[ix * cell, iy * cell, lo - 5] for ix, iy in pts], physicsClientId=cid)
            err = max(abs(r[3][2] - h[iy, ix]) for r, (ix, iy) in zip(rays, pts))
        z0 = spawn_height(h, cell, v, x, y, yaw)
        car = p.loadURDF(path_urdf, [x, y, z0], p.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=cid)
        joints = {p.getJointInfo(car, j, physicsClientId=cid)[1].decode(): j for j in range(p.getNumJoints(car, physicsClientId=cid))}
        for j in range(-1, p.getNumJoints(car, physicsClientId=cid)):
            p.changeDynamics(car, j, lateralFriction=v["friction"], physicsClientId=cid)
        susp = [joints[f"susp{i}"] for i in range(4)]
        # The suspension is a spring and damper applied as a joint force each step.
        p.setJointMotorControlArray(car, susp, p.VELOCITY_CONTROL, forces=[0.0] * 4, physicsClientId=cid)
        spin = [joints[f"spin{i}"] for i in range(4)]
        steer = [joints["steer0"], joints["steer3"]]
        ctl = Controller(v, dt)
        path, last = 0.0, [x, y]
        t0 = time.perf_counter()
        for i in range(steps):
            t = i * dt
            rates, angles = ctl(task["speed_mps"], math.radians(task["steer_amplitude_deg"]) * math.sin(2 * math.pi * t / task["steer_period_s"]))
            qs = p.getJointStates(car, susp, physicsClientId=cid)
            forces = [k * (rest - q[0]) - c * q[1] for q in qs]
            p.setJointMotorControlArray(car, susp, p.TORQUE_CONTROL, forces=forces, physicsClientId=cid)
            p.setJointMotorControlArray(car, spin, p.VELOCITY_CONTROL, targetVelocities=rates, forces=[v["max_wheel_torque_nm"]] * 4, physicsClientId=cid)
            p.setJointMotorControlArray(car, steer, p.POSITION_CONTROL, targetPositions=angles, forces=[2000.0] * 2, physicsClientId=cid)
            ts = time.perf_counter()
            p.stepSimulation(physicsClientId=cid)
            engine += time.perf_counter() - ts
            pos = p.getBasePositionAndOrientation(car, physicsClientId=cid)[0]
            path += math.hypot(pos[0] - last[0], pos[1] - last[1])
            last = [pos[0], pos[1], pos[2]]
            taken += 1
            if not inside(h, cell, task, last):
                break
        wall += time.perf_counter() - t0
        drives.append({"end": last, "path_m": path, "edge": not inside(h, cell, task, last)})
        p.disconnect(physicsClientId=cid)
    import importlib.metadata

    return {"engine": "pybullet", "version": importlib.metadata.version("pybullet"), "steps": taken, "wall_s": wall, "engine_wall_s": engine, "sim_s": taken * dt, "drives": drives, "terrain_error_m": err}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--engine", choices=["mujoco", "pybullet"], required=True)
    ap.add_argument("--dir", required=True)
    a = ap.parse_args()
    h, cell, task = load(a.dir)
    r = run_mujoco(h, cell, task) if a.engine == "mujoco" else run_pybullet(h, cell, task, a.dir)
    print(json.dumps(r))


if __name__ == "__main__":
    main()
