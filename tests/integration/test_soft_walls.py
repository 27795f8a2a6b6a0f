"""One soft grain against the pistons, the side walls, the partition faces and their edges,
compared with the event-driven engine on the same geometry (edmd.geometry, edmd.physics)."""
import math

import numpy as np
import pytest

import edmd
from edmd.engines.event.engine import EventEngine
from edmd.engines.soft.engine import SoftEngine
from edmd.surfaces import piston_state

CELL = edmd.SpaceGrainsCell()
GEOM = CELL.kernel_array()
R = 0.5e-3


def both(grains, pos, vel, t0, t1, om=None):
    """Outgoing (velocity, spin, stats) of the soft and the event engine."""
    out = []
    for cls in (SoftEngine, EventEngine):
        eng = cls(CELL, grains, np.array([pos], float), np.array([vel], float),
                  None if om is None else np.array([om], float), time=t0)
        eng.advance(t1)
        out.append((eng.velocities[0], eng.angular_velocities[0], eng.stats, eng.positions[0]))
    return out


@pytest.mark.parametrize("eighth", range(8))
@pytest.mark.parametrize("side", [0, 1])
def test_piston_collision_at_several_phases(side, eighth):
    """A grain launched at a piston at phase 2 pi k / 8: same outgoing velocity within 1 %."""
    grains = edmd.Grains(n_grains=1, restitution=0.9, tc=0)
    T = CELL.period
    t0 = 3 * T + eighth * T / 8
    gap = 2e-5                                     # about 50 us before the contact
    sgn = 1.0 if side == 0 else -1.0               # into the cell
    zp, vp = piston_state(t0, side, GEOM)
    speed = 0.4                                    # > A w = 0.314: always approaching
    pos = (7.5e-3, 7.5e-3, zp + sgn * (R + gap))
    vel = (0.05, -0.03, -sgn * speed)
    t1 = t0 + 4e-4
    (vs, _, ss, ps), (vh, _, sh, ph_) = both(grains, pos, vel, t0, t1)
    rel = np.linalg.norm(vs - vh) / np.linalg.norm(vh)
    print(f"side {side} phase {eighth}/8: soft vz {vs[2]:+.5f} hard vz {vh[2]:+.5f} "
          f"(rel. diff {rel:.2e}), piston v {vp:+.4f}")
    assert ss["piston_collisions"] == sh["piston_collisions"] == 1
    assert rel < 0.01
    # outgoing: away from the piston (relative to it)
    _, vp1 = piston_state(t1, side, GEOM)
    assert sgn * (vs[2] - vp1) > 0 and sgn * (vh[2] - vp1) > 0


@pytest.mark.parametrize("mu", [0.0, 0.3])
@pytest.mark.parametrize("angle", [0, 30, 60])
def test_side_wall_collision(angle, mu):
    """Grain against the wall x = 0 at an angle from the normal (with spin, with friction)."""
    probe = SoftEngine(CELL, edmd.Grains(n_grains=1, friction=mu), [[5e-3, 5e-3, 0]],
                       [[0, 0, 0]])
    beta0_wall = probe.sticking_restitution[1]
    grains = edmd.Grains(n_grains=1, restitution=0.9, friction=mu, tc=0,
                         tangential_restitution=beta0_wall)
    a = math.radians(angle)
    speed = 0.5
    pos = (R + 1e-5, 7.5e-3, 3e-3)
    vel = (-speed * math.cos(a), speed * math.sin(a), 0.0)
    om = (0.0, 0.0, 200.0)
    (vs, ws, ss, _), (vh, wh, sh, _) = both(grains, pos, vel, 0.0, 3e-4, om)
    rel = np.linalg.norm(vs - vh) / np.linalg.norm(vh)
    wrel = np.linalg.norm(ws - wh) / max(np.linalg.norm(wh), 1.0)
    print(f"angle {angle} mu {mu}: soft v {vs}, hard v {vh} (rel. diff {rel:.2e}); "
          f"spin soft {ws[2]:.2f} hard {wh[2]:.2f}")
    assert ss["wall_collisions"] == sh["wall_collisions"] == 1
    assert rel < 0.01
    assert abs(ws[2] - wh[2]) < 0.02 * max(abs(wh[2]), speed / R) or wrel < 0.02


@pytest.mark.parametrize("where", ["face_x", "face_y", "edge_x_top", "edge_y_bottom"])
def test_partition_face_and_edge(where):
    """Partition faces (planes x = 15 mm, y = 15 mm for |z| <= 15 mm) and their end edges.

    Faces: same outgoing velocity within 1 %. Edges are lines: the soft grain rolls a little
    around the line during the contact (its normal turns by 0.4-0.8 deg, twice as fast as
    against a grain, for the contact radius is R), so hard and soft differ by up to 1.5 %;
    in the soft contact's own frame (entry normal in, exit normal out) eps is 0.902 and the
    tangential speed is conserved (see test_edge_collision_in_its_own_frame)."""
    grains = edmd.Grains(n_grains=1, restitution=0.9, tc=0)
    h2 = CELL.partition_height / 2
    mid = CELL.width / 2
    if where == "face_x":
        pos, vel = (mid - R - 1e-5, 5e-3, 2e-3), (0.4, 0.1, 0.2)
    elif where == "face_y":
        pos, vel = (5e-3, mid + R + 1e-5, -4e-3), (-0.1, -0.4, 0.1)
    elif where == "edge_x_top":
        # centre above the edge line (x = 15 mm, z = 15 mm), the normal oblique
        u = np.array([-0.3, 0.8]) / math.hypot(0.3, 0.8) * (R + 1e-5)
        pos, vel = (mid + u[0], 5e-3, h2 + u[1]), (0.05, 0.05, -0.4)
    else:
        u = np.array([0.5, -0.6]) / math.hypot(0.5, 0.6) * (R + 1e-5)
        pos, vel = (5e-3, mid + u[0], -h2 + u[1]), (0.02, -0.1, 0.4)
    (vs, _, ss, _), (vh, _, sh, _) = both(grains, pos, vel, 0.0, 2e-4)
    rel = np.linalg.norm(vs - vh) / np.linalg.norm(vh)
    print(f"{where}: soft v {vs}, hard v {vh} (rel. diff {rel:.2e}); "
          f"soft {ss['wall_collisions']}/{ss['edge_collisions']}, "
          f"hard {sh['wall_collisions']}/{sh['edge_collisions']} wall/edge")
    assert ss["wall_collisions"] == sh["wall_collisions"] == 1
    assert ss["edge_collisions"] == sh["edge_collisions"] == (1 if "edge" in where else 0)
    assert rel < (0.02 if "edge" in where else 0.01)


@pytest.mark.parametrize("u", [(0.5, -0.6), (-0.3, 0.8), (0.0, -1.0)])
def test_edge_collision_in_its_own_frame(u):
    """Against the edge line y = 15 mm, z = -+15 mm: eps along the entry normal in and the exit
    normal out, tangential speed (perpendicular to the normal) conserved (a central force
    about the line), and the time-step error shrinking with dt."""
    grains = edmd.Grains(n_grains=1, restitution=0.9, tc=0)
    h2, mid = CELL.partition_height / 2, CELL.width / 2
    u = np.array(u) / math.hypot(*u)
    edge = np.array([0.0, mid, h2 if u[1] > 0 else -h2])
    p0 = edge + np.r_[5e-3, u * (R + 1e-9)]
    v0 = np.array([0.02, -0.4 * u[0] - 0.1 * u[1], -0.4 * u[1] + 0.1 * u[0]])
    n_in = -np.r_[0.0, u]
    errors = []
    for spc in (50, 200):
        eng = SoftEngine(CELL, grains, [p0], [v0], steps_per_contact=spc)
        eng.advance(1e-4)
        p, v = eng.positions[0], eng.velocities[0]
        r, w = (p - edge)[1:], v[1:]
        a, b, c = w @ w, -(r @ w), r @ r - R * R
        s = (-b - math.sqrt(b * b - a * c)) / a
        n_exit = -np.r_[0.0, (r - w * s) / R]
        e = -(v @ n_exit) / (v0 @ n_in)
        t_ratio = np.linalg.norm(v - (v @ n_exit) * n_exit) / np.linalg.norm(v0 - (v0 @ n_in) * n_in)
        print(f"edge u = {u.round(3)}: {spc} steps/contact: eps {e:.5f}, tangential ratio "
              f"{t_ratio:.7f}, normal turned {math.degrees(math.acos(n_in @ n_exit)):.2f} deg")
        assert e == pytest.approx(0.9, rel=0.01)
        assert t_ratio == pytest.approx(1.0, abs=1e-5)
        errors.append(abs(e - 0.9))
    assert errors[1] < errors[0]


def test_grain_never_leaves_the_cell():
    """A driven run: every grain stays inside the walls and pistons (up to the soft overlap)."""
    grains = edmd.Grains(n_grains=60)
    sim = edmd.Simulation(CELL, grains, seed=5, engine="soft")
    worst = 0.0
    for k in range(1, 9):
        sim.engine.advance(k * CELL.period / 8)
        p = sim.positions
        zb, zt = CELL.piston_positions(sim.time)
        lo = np.array([0.0, 0.0, zb])
        hi = np.array([CELL.width, CELL.width, zt])
        worst = max(worst, float(np.max(lo + R - p)), float(np.max(p - (hi - R))))
    # the largest overlap: R/100 at twice the piston speed, sqrt(2) more against a wall
    assert worst < 0.05 * R
    assert sim.engine.stats["piston_collisions"] > 0


@pytest.mark.parametrize("cap", ["positive", "absolute"])
@pytest.mark.parametrize("partner", ["wall", "grain"])
def test_the_friction_bound_of_a_sliding_contact(partner, cap):
    """A spinning grain hitting the wall x = 0 (or a grain at rest) slides through the whole
    contact, so its tangential impulse is mu times the normal load integrated over the contact: the
    repulsive part only (``positive``, mu max(F_n, 0)) or all of it (``absolute``, LAMMPS' mu
    |F_n|). The load from the linear spring-dashpot's exact solution, m_eff x'' = -(k x +
    gamma x'), x(0) = 0; 800 steps a contact, where the integrator's impulses are within 2e-4
    of it (4e-3 at the default 50)."""
    mu, vn, spin = 0.3, 0.1, 2e3     # R spin = 1 m/s >> vn: the contact point slides all along
    grains = edmd.Grains(n_grains=1 if partner == "wall" else 2, restitution=0.6, friction=mu, tc=0)
    # a spinning grain, so that the contact stays where it began (a grain gliding past another
    # would leave it early)
    if partner == "wall":
        pos, vel, om = [[R + 1e-7, 7.5e-3, 3e-3]], [[-vn, 0.0, 0.0]], [[0.0, 0.0, spin]]
    else:
        pos, vel = [[5e-3, 7.5e-3, 3e-3], [5e-3 + 2 * R + 1e-7, 7.5e-3, 3e-3]], [[vn, 0.0, 0.0], [0.0, 0.0, 0.0]]
        om = [[0.0, 0.0, spin], [0.0, 0.0, 0.0]]
    eng = SoftEngine(CELL, grains, pos, vel, om, friction_cap=cap, steps_per_contact=800)
    m = grains.mass
    m_eff, gamma = (m, eng.wall_damping) if partner == "wall" else (m / 2, eng.damping)
    k = eng.stiffness
    eng.advance(4 * eng.wall_contact_duration)
    w0, zeta = math.sqrt(k / m_eff), gamma / (2 * math.sqrt(k * m_eff))
    w = w0 * math.sqrt(1 - zeta**2)
    t = np.linspace(0.0, math.pi / w, 200_001)            # the overlap x > 0 until pi / w
    decay = np.exp(-zeta * w0 * t)
    x, dx = vn / w * decay * np.sin(w * t), vn * decay * (np.cos(w * t) - zeta * w0 / w * np.sin(w * t))
    force = k * x + gamma * dx
    load = np.abs(force) if cap == "absolute" else np.maximum(force, 0.0)
    impulse = mu * np.trapezoid(load, t) / m                # [m/s]
    assert eng.stats["wall_collisions" if partner == "wall" else "collisions"] == 1
    assert abs(eng.velocities[0, 1]) == pytest.approx(impulse, rel=1e-3)
    # what separates the two bounds, the attractive end's load: 2 % (20 tolerances) here
    attractive = mu * np.trapezoid(np.minimum(force, 0.0), t) / m
    assert abs(attractive) > 0.015 * (mu * np.trapezoid(np.maximum(force, 0.0), t) / m)


def test_the_friction_bound_is_a_known_one():
    with pytest.raises(edmd.params.ParameterError, match="friction_cap='lammps' must be one of positive, absolute"):
        SoftEngine(CELL, edmd.Grains(n_grains=1), [[5e-3, 5e-3, 0]], [[0, 0, 0]], friction_cap="lammps")
