"""Plot the ego's dynamics: friction circle, steady-state turning, and the action-145 exploit before/after.

Writes ``docs/images/dynamics_sweep.png`` (2 x 2 panels) and prints the figures quoted in
``docs/dynamics.md``:

- friction circle: longitudinal against lateral acceleration, measured from the trajectories
  (second differences of the positions, split along and across the velocity) of all 147 actions
  held for 6 s from 0, 5, 15 and 30 m/s;
- turning: path radius against speed for the table's steers 0.1, 0.25 and 0.5, held with a
  speed controller for 30 s (up to the first speed where holding it spins the car), and coasting
  into the steer from 10-30 m/s (radius over the first second), beside the radius of the kinematic model
  and the grip limit ``v^2 / (mu g)``;
- action 145 (steer 0.5, throttle 0.9) held from rest for 100 s (2,000 steps): speed and lateral
  acceleration, for this model and for the kinematic bicycle with linear 70 deg steering that
  town-gym used before its friction-limited model.

Usage: python examples/plot_dynamics.py [--out docs/images] [--dpi 130]
"""

import argparse
import math
from pathlib import Path

import numpy as np

from town_gym.vehicle.actions import ACTION_TABLE
from town_gym.vehicle.dynamics import EgoParams, initial_state, step

DT = 0.05
P = EgoParams()
G = P.gravity


def kinematic_step_before(state, steer, throttle):
    """The model before the friction-limited one: kinematic bicycle, steer * 70 deg, no grip limit.

    Returns ``(x, y, yaw, speed)`` after one 0.05 s step (no brake; enough for action 145).
    """
    x, y, yaw, v0 = state
    drive = throttle * min(P.max_drive_force, P.max_power / max(v0, 1e-9))  # no speed limiter
    resist = P.drag_coefficient * v0 * v0 + P.rolling_resistance * P.mass * G if v0 > 0.0 else 0.0
    v1 = max(0.0, v0 + (drive - resist) / P.mass * DT)
    tan_d = math.tan(steer * P.max_steer_angle)
    beta = math.atan(P.rear_axle_to_center * tan_d / P.wheelbase)
    v = 0.5 * (v0 + v1)
    dyaw = v * math.cos(beta) * tan_d / P.wheelbase * DT
    heading = yaw + 0.5 * dyaw + beta
    return x + v * math.cos(heading) * DT, y + v * math.sin(heading) * DT, yaw + dyaw, v1


def path_accelerations(xy):
    """(longitudinal, lateral) acceleration along and across the velocity, m/s^2, at inner samples."""
    acc = (xy[2:] - 2.0 * xy[1:-1] + xy[:-2]) / DT**2
    vel = (xy[2:] - xy[:-2]) / (2.0 * DT)
    speed = np.maximum(np.hypot(vel[:, 0], vel[:, 1]), 1e-9)
    along = (acc[:, 0] * vel[:, 0] + acc[:, 1] * vel[:, 1]) / speed
    across = (acc[:, 1] * vel[:, 0] - acc[:, 0] * vel[:, 1]) / speed
    moving = speed > 0.05
    return along[moving], across[moving]


def friction_sweep():
    """All 147 actions for 6 s from several speeds: (speed at start, a_long, a_lat) arrays."""
    v0s, lon, lat = [], [], []
    for v0 in (0.0, 5.0, 15.0, 30.0):
        for control in ACTION_TABLE:
            s = initial_state(P, 0.0, 0.0, 0.0, v0)
            xy = [(s.x, s.y)]
            for _ in range(120):
                s = step(P, s, *control, DT)
                xy.append((s.x, s.y))
            a, b = path_accelerations(np.array(xy))
            lon.append(a)
            lat.append(b)
            v0s.append(np.full(len(a), v0))
    return np.concatenate(v0s), np.concatenate(lon), np.concatenate(lat)


def steady_turn(steer, v_target):
    """Hold ``steer`` and a speed for 30 s; (speed, path radius, spun) over the last 10 s."""
    s = initial_state(P, 0.0, 0.0, 0.0, v_target)
    xy, speeds, spun = [], [], False
    for k in range(600):
        e = v_target - s.speed
        s = step(P, s, steer, min(1.0, max(0.0, 0.1 + 0.3 * e)), min(1.0, max(0.0, -0.3 * e)), DT)
        spun = spun or abs(s.slip) > math.radians(60.0)
        if k >= 400:
            xy.append((s.x, s.y))
            speeds.append(s.speed)
    p = np.array(xy)
    a = np.c_[2.0 * p, np.ones(len(p))]
    cx, cy, c = np.linalg.lstsq(a, (p**2).sum(1), rcond=None)[0]
    return float(np.mean(speeds)), math.sqrt(c + cx * cx + cy * cy), spun


def coasting_turn(steer, v0):
    """Coast into ``steer`` at ``v0`` (no throttle): (mean speed, median path radius) over 0.3-1.3 s."""
    s = initial_state(P, 0.0, 0.0, 0.0, v0)
    xy = [(s.x, s.y)]
    for _ in range(27):
        s = step(P, s, steer, 0.0, 0.0, DT)
        xy.append((s.x, s.y))
    xy = np.array(xy[5:])
    vel = (xy[2:] - xy[:-2]) / (2.0 * DT)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    _, a_lat = path_accelerations(xy)
    return float(speed.mean()), float(np.median(speed**2 / np.maximum(np.abs(a_lat), 1e-9)))


def exploit(before):
    """Action 145 held from rest for 2,000 steps: (time, speed km/h, |a_lat| m/s^2)."""
    if before:
        st = (0.0, 0.0, 0.0, 0.0)
        xy, v = [(0.0, 0.0)], [0.0]
        for _ in range(2000):
            st = kinematic_step_before(st, 0.5, 0.9)
            xy.append(st[:2])
            v.append(st[3])
    else:
        s = initial_state(P, 0.0, 0.0, 0.0)
        xy, v = [(0.0, 0.0)], [0.0]
        for _ in range(2000):
            s = step(P, s, 0.5, 0.9, 0.0, DT)
            xy.append((s.x, s.y))
            v.append(s.speed)
    xy = np.array(xy)
    acc = (xy[2:] - 2.0 * xy[1:-1] + xy[:-2]) / DT**2
    vel = (xy[2:] - xy[:-2]) / (2.0 * DT)
    speed = np.maximum(np.hypot(vel[:, 0], vel[:, 1]), 1e-9)
    a_lat = np.abs(acc[:, 1] * vel[:, 0] - acc[:, 0] * vel[:, 1]) / speed
    t = np.arange(1, len(xy) - 1) * DT
    return t, np.array(v[1:-1]) * 3.6, a_lat


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/images", help="output folder")
    parser.add_argument("--dpi", type=int, default=130)
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 9))
    mu_g = P.friction * G

    v0s, lon, lat = friction_sweep()
    ring = np.hypot(lon, lat)
    print(f"friction sweep: {len(lon)} samples, max |a_lat| {np.abs(lat).max():.2f} m/s^2, "
          f"max |a| {ring.max():.2f} m/s^2 (mu g = {mu_g:.2f})")
    a = ax[0, 0]
    colours = ("tab:green", "tab:blue", "tab:orange", "tab:red")
    for v0, colour in zip((0.0, 5.0, 15.0, 30.0), colours, strict=True):
        m = v0s == v0
        a.scatter(lat[m] / G, lon[m] / G, s=1, alpha=0.3, color=colour, label=f"from {v0:.0f} m/s")
    phi = np.linspace(0.0, 2.0 * math.pi, 200)
    a.plot(np.cos(phi) * P.friction, np.sin(phi) * P.friction, "k--", lw=1, label=f"mu g (mu = {P.friction})")
    a.set_aspect("equal")
    a.set_xlim(-1.2, 1.2)
    a.set_ylim(-1.2, 1.2)
    a.set_xlabel("lateral acceleration (g, + left)")
    a.set_ylabel("longitudinal acceleration (g)")
    a.set_title("Friction circle: 147 actions x 4 start speeds, 6 s each")
    a.legend(loc="lower left", fontsize=7, markerscale=6)

    a = ax[0, 1]
    speeds = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0]
    print("steady turning (steer, target m/s, speed m/s, radius m, kinematic radius m, spun):")
    for steer, colour in ((0.1, "tab:blue"), (0.25, "tab:orange"), (0.5, "tab:red")):
        before = math.hypot(P.rear_axle_to_center, P.wheelbase / math.tan(steer * P.max_steer_angle))
        rows = [(v,) + steady_turn(steer, v) for v in speeds]
        ok = []
        for v, sp, r, spun in rows:
            print(f"  {steer:4.2f} {v:5.1f} {sp:5.2f} {r:7.2f} {before:6.2f} {spun}")
            if spun:
                break  # past the grip limit there is no steady state: holding the speed spins the car
            ok.append((sp, r))
        a.plot([q[0] for q in ok], [q[1] for q in ok], "o-", color=colour, ms=4,
               label=f"steer {steer}, speed held")
        coast = [coasting_turn(steer, v) for v in (10.0, 15.0, 20.0, 25.0, 30.0)]
        print(f"  coasting in, steer {steer}: " + ", ".join(f"{sp:.1f} m/s {r:.1f} m" for sp, r in coast))
        a.plot([q[0] for q in coast], [q[1] for q in coast], "s--", color=colour, mfc="none", ms=5, lw=0.8,
               label=f"steer {steer}, coasting in (first second)")
        a.axhline(before, color=colour, ls=":", lw=1)
    vv = np.linspace(0.5, 31.0, 100)
    a.plot(vv, vv**2 / mu_g, "k--", lw=1, label="grip limit v^2 / (mu g)")
    a.set_yscale("log")
    a.set_ylim(3.0, 300.0)
    a.set_xlabel("speed (m/s)")
    a.set_ylabel("path radius of the centre (m)")
    a.set_title("Turning radius (dotted: before, at any speed)")
    a.legend(fontsize=7)

    for before, colour, name in ((True, "tab:gray", "before (kinematic, no grip limit)"),
                                 (False, "tab:red", "now (friction-limited)")):
        t, v, a_lat = exploit(before)
        print(f"action 145, {name}: max speed {v.max():.1f} km/h, max a_lat {a_lat.max() / G:.2f} g")
        ax[1, 0].plot(t, v, color=colour, label=name)
        ax[1, 1].plot(t, np.maximum(a_lat / G, 1e-3), color=colour, lw=0.8, label=name)
    ax[1, 0].set_xlabel("time (s)")
    ax[1, 0].set_ylabel("speed (km/h)")
    ax[1, 0].set_title("Action 145 (steer 0.5, throttle 0.9) held from rest")
    ax[1, 0].legend(fontsize=7)
    ax[1, 1].axhline(P.friction, color="k", ls="--", lw=1, label="mu g")
    ax[1, 1].set_yscale("log")
    ax[1, 1].set_xlabel("time (s)")
    ax[1, 1].set_ylabel("lateral acceleration (g)")
    ax[1, 1].set_title("Action 145: lateral acceleration from the trajectory")
    ax[1, 1].legend(fontsize=7)
    fig.tight_layout()
    out = Path(args.out) / "dynamics_sweep.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=args.dpi)
    plt.close(fig)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
