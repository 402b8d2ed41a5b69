"""The Andros as a MuJoCo multibody, generated from ``ipd.core.profile`` (issue 13).

Bodies (SI units in the MJCF; every number comes from the ``PlatformProfile``):

* ``chassis``: a free body whose frame origin is the centre of the main-track contact line (the
  kinematic world's C), x forward, z up. Its inertia is a box of the deck's size with the whole mass
  less the flippers' at ``(com_forward_in, 0, com_height_in)``. Its belly box collides.
* Main tracks: on each side a row of small wheels (spheres of ``track_radius_in``) on hinge joints,
  axle to axle, every ``WHEEL_PITCH_IN`` (1 in; the flippers' every 1.5 in), so a nosing between two
  wheels pokes in less than 0.05 in: the belt's stiffness. Each wheel has a velocity servo at the
  side's belt speed.
* Front and rear flipper pairs: one hinge each at the front / rear axle (+ raises the tip), range
  ``flipper_min_deg..flipper_max_deg``, a velocity servo at ``flipper_rate_deg_s`` per 100 %
  (a self-locking worm: it holds; needing more than ``flipper_torque_limit_nm`` is a hazard);
  each flipper belt a row of wheels out to the tip
  ``flipper_length_in`` from the axle, driven with the main belt (the Andros drives flipper belts off
  the main sprockets).
* Sites ``ir_front`` / ``ir_rear``: the GP2D12s, ``ir_height_in`` above the contact line, beam (site
  z axis) perpendicular to the chassis, downwards; MuJoCo rangefinders read along it.

Tracks as rows of driven wheels is how MuJoCo users model tracked vehicles (MuJoCo has no belt
primitive); spheres keep every contact a cheap sphere/box test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ipd.core.profile import PlatformProfile
from ipd.hardware.sim.physics.stairs import IN, Flight

LB = 0.45359237  # kg per lb
# Wheel spacing. A real belt is a tensioned band: a nosing under it meets the belt's own normal. A
# row of 3 in wheels at pitch p leaves grooves: a nosing between two wheels meets them with its normal
# tilted up to asin(p / 2 / r) from the belt's, which adds that much to the slope the drive must climb
# (the traction needed is tan(pitch + tilt)). At the apex of a 7/11 flight the whole robot rests on
# two nosings at 32.5 deg: with 1.5 in main wheels (14.5 deg) that asks tan(47 deg) = 1.07 of a 1.0
# tread and the belt stalls in a groove (the robot rocked in place for minutes at 20 % drive); at
# 1 in (9.6 deg) tan(42 deg) = 0.90 climbs. The flippers' belts, loaded only while they reach for
# or catch on a nosing, keep 1.5 in (nv 260 instead of 300: each wheel is two joints).
WHEEL_PITCH_IN = 1.0
FLIPPER_WHEEL_PITCH_IN = 1.5


def groove_tilt_rad(profile: PlatformProfile) -> float:
    """The most a nosing's contact normal on the main belt's wheel row tilts from the belt's own:
    asin(pitch / 2 r), 9.6 deg for 3 in wheels every 1 in."""
    return math.asin(WHEEL_PITCH_IN / (2.0 * profile.track_radius_in))


def contact_friction(traction: float, profile: PlatformProfile) -> float:
    """The MuJoCo friction coefficient that gives the wheel row a belt's ``traction`` on a nosing.

    A continuous belt of traction coefficient mu climbs a slope beta while tan(beta) < mu; the wheel
    row, meeting a nosing in a groove with its normal tilted by up to ``groove_tilt_rad``, only while
    tan(beta + tilt) < its contact friction. The flight's friction is the belt's (a property of the
    surface and the cleated band: ``StairOptions.friction``); the model's contacts get
    tan(atan(mu) + tilt), so the wheel row climbs exactly where the belt would. Where a wheel's
    bottom meets a flat tread (no tilt) that grips more than mu (1.37x at mu 0.6, 1.22x at 1.2): slides
    and spins on a flat surface start a little later than a belt's. The flippers' rows (1.5 in,
    14.5 deg) get the main belt's correction: they carry load only while they reach or catch."""
    return math.tan(math.atan(traction) + groove_tilt_rad(profile))


# Idlers sit this far inside the belt line, the end rollers on it: on flat ground a belt bears on its
# end rollers (8 contacts for the robot, not 48, which is most of the step's cost) and a nosing pressing
# the belt between them meets an idler after 0.1 in.
IDLER_SAG_IN = 0.1
WHEEL_MASS_KG = 0.4  # one idler (urethane-tyred, 6 in): engineering estimate
ROBOT_FRICTION = 0.05  # MuJoCo takes the larger of two geoms' friction: the surface's governs
# Servo gains: high enough that the belt and flipper follow their command within a few percent under
# load (wheel: 88 N m limit at 0.4 rad/s error; flipper: its whole torque at 2 deg/s error), low
# enough for the implicit integrator at the chosen step.
WHEEL_KV = 2000.0  # N m s/rad: 1 % belt-speed error at 300 N traction on a wheel
FLIPPER_KV = 16000.0  # N m s/rad: the motor's whole torque at a 4 deg/s error
# The motor drives' speed ramps (first-order time constants): a 220 kg robot's belts come up to
# speed in ~0.3 s (0.1 g at 8 in/s: no wheelie, no launch), the flippers' worm gears in ~0.1 s.
BELT_RAMP_S = 0.1
FLIPPER_RAMP_S = 0.03
# Reflected inertia of the gear trains (armature): a flipper's ~300:1 worm drive reflects its motor
# rotor's ~5e-5 kg m^2 as ~5 kg m^2 at the flipper; a side's belt drive (~1e-3 kg m^2 rotor through
# ~150:1 to the sprocket, plus the belt) ~20 kg m^2, shared by the ~20 wheels it moves: 1 kg m^2 each.
# Physically there, and it matters: MuJoCo's friction is a soft constraint whose stiffness scales with
# the inertia behind the contact, so a light wheel creeps backwards on a loaded nosing.
FLIPPER_ARMATURE = 5.0
# The flipper's end stops are steel on steel: a harder constraint impedance than MuJoCo's default
# (0.9-0.95) keeps the servo's push from sinking the flipper more than ~1 deg past them.
FLIPPER_STOP_SOLIMP = "0.99 0.99 0.001"
WHEEL_ARMATURE = 1.0
# Skid steer: a rubber track slides sideways far more easily than it grips lengthwise. Lengthwise
# the cleats shear the surface (the tread's friction mu governs); sideways the belt scrubs, its
# cleats riding over the surface and its pads flexing, at a lateral resistance coefficient mu_t of
# ~0.3 for a cleated rubber belt on concrete or carpet (engineering estimate, the low end of the
# 0.3-0.7 lateral resistance coefficients skid-steer analyses use for tracks on firm ground, e.g.
# Wong, Theory of Ground Vehicles, ch. 7). A skid-steered vehicle turns in place only if
# mu_t L / 4 < mu B / 2, i.e. mu_t / mu < 2 B / L (0.85 for 40 in belts on a 17 in gauge, 0.47 with
# the flippers down, 72 in); isotropic contact friction makes mu_t = mu and pins it. Each wheel
# therefore rolls sideways on a passive hinge against a Coulomb torque (scrub_torque_nm).
LATERAL_SCRUB = 0.3
SCRUB_ARMATURE = 1.0  # kg m^2: a small reflected inertia keeps the sideways roll well conditioned
TIMESTEP_S = 0.0125  # 4 steps a 20 Hz tick
# Contact time constant: MuJoCo wants at least 2 steps (its default 0.02 s needs a 0.01 s step); at
# 0.025 s a loaded contact settles within ~0.1 mm, far inside the belt's own compliance.
CONTACT_TIMECONST_S = 2 * TIMESTEP_S
SOLVER_ITERATIONS = 4  # Newton converges in 1-3 here; a cap, not a target
# Friction cones: elliptic. MuJoCo's pyramidal cone writes a contact's force along the edges
# n +- mu t, coupling the normal force to the friction, and sliding contacts under it gain energy in
# this model (our reading of the cause: the soft constraint's reference acceleration along an edge
# sees a slipping wheel's mu v_t as approach). Measured on a level landing, belts at 50 % for 3 s
# with the treads at mu 0.05 (every wheel slipping): the pyramidal cone threw the robot 1700 in up at
# over 1000 in/s (nearer the edge the integration diverged); at mu 0.3, 900 in/s. With elliptic
# cones the robot drove 11 in at 4-8 in/s, as its belts.
FRICTION_CONE = "elliptic"
# Contact filtering (MuJoCo collides a pair when contype & conaffinity matches either way): robot
# geoms collide with the stairs, never with each other; only the end rollers and the belly with the
# flat floor, which can never press a belt between its rollers (an idler-floor pair is a narrow-phase
# test every step for nothing).
_ROBOT = 'contype="2" conaffinity="0"'
_ROBOT_FLOOR = 'contype="6" conaffinity="0"'
_WORLD = 'contype="0" conaffinity="2"'
_FLOOR = 'contype="0" conaffinity="4"'


@dataclass(frozen=True, slots=True)
class Layout:
    """Where the generated parts sit, in the chassis frame (inches), for sensors and truth."""

    main_wheels_x_in: tuple[float, ...]
    flipper_wheels_in: tuple[float, ...]  # distances from the axle along a flipper
    half_length_in: float
    radius_in: float
    left_y_in: float
    flipper_y_in: float


def layout(profile: PlatformProfile) -> Layout:
    half = profile.chassis_length_in / 2.0
    n = max(2, round(profile.chassis_length_in / WHEEL_PITCH_IN) + 1)
    xs = tuple(-half + i * profile.chassis_length_in / (n - 1) for i in range(n))
    nf = max(1, round(profile.flipper_length_in / FLIPPER_WHEEL_PITCH_IN))
    fl = tuple(profile.flipper_length_in * (j + 1) / nf for j in range(nf))
    return Layout(
        xs,
        fl,
        half,
        profile.track_radius_in,
        profile.track_gauge_in / 2.0,
        profile.track_gauge_in / 2.0 + profile.flipper_outboard_in,
    )


def scrub_torque_nm(p: PlatformProfile) -> float:
    """The Coulomb torque on each wheel's sideways roll: a uniformly loaded belt pair resists a turn
    in place with mu_t W L / 4 (the lateral scrub integrated along both belts); on flat ground the
    model bears on its four end rollers, at L / 2, so each gives mu_t W / 16 sideways for the same
    scrub moment (the contact's friction caps it at mu N where a wheel carries less)."""
    weight_n = p.mass_lb * LB * 9.81
    return LATERAL_SCRUB * weight_n / 16.0 * p.track_radius_in * IN


def _f(*v: float) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def robot_mjcf(profile: PlatformProfile, lay: Layout) -> tuple[str, str]:
    """(body XML, actuator XML) for the Andros."""
    p, r = profile, profile.track_radius_in * IN
    n_wheels = 2 * len(lay.main_wheels_x_in) + 4 * len(lay.flipper_wheels_in)
    m_flip = p.flipper_pair_mass_lb * LB
    m_chassis = p.mass_lb * LB - 2 * m_flip - n_wheels * WHEEL_MASS_KG
    lx, wy = p.chassis_length_in * IN, p.chassis_width_in * IN
    hz = p.chassis_height_in * IN
    ixx = m_chassis * (wy**2 + hz**2) / 12.0
    iyy = m_chassis * (lx**2 + hz**2) / 12.0
    izz = m_chassis * (lx**2 + wy**2) / 12.0
    com = (p.com_forward_in * IN, 0.0, p.com_height_in * IN)
    belly_z = (p.belly_clearance_in + p.chassis_height_in / 2.0) * IN
    scrub = scrub_torque_nm(p)
    body = [
        '<body name="chassis" pos="0 0 0">',
        '<freejoint name="root"/>',
        f'<inertial pos="{_f(*com)}" mass="{m_chassis:.6g}" diaginertia="{_f(ixx, iyy, izz)}"/>',
        f'<geom name="belly" type="box" pos="{_f(0, 0, belly_z)}" size="{_f(lx / 2, wy / 2, hz / 2)}" '
        f'{_ROBOT_FLOOR} friction="{ROBOT_FRICTION}" rgba="0.35 0.4 0.3 1"/>',
        f'<site name="com" pos="{_f(*com)}" size="0.01"/>',
    ]
    for name, u in (("ir_front", p.ir_front_x_in), ("ir_rear", p.ir_rear_x_in)):
        body.append(
            f'<site name="{name}" pos="{_f(u * IN, 0, p.ir_height_in * IN)}" euler="180 0 0" size="0.01"/>'
        )
    acts = []
    for side, y in (("L", lay.left_y_in), ("R", -lay.left_y_in)):
        last = len(lay.main_wheels_x_in) - 1
        for i, x in enumerate(lay.main_wheels_x_in):
            name = f"w{side}{i}"
            end = i in (0, last)
            body.append(_wheel(name, (x * IN, y * IN, r), r if end else r - IDLER_SAG_IN * IN, end, scrub))
            acts.append(_servo(name, WHEEL_KV, BELT_RAMP_S))
    # Flippers: hinge at the axle (z = r above the contact line); + raises the tip.
    m_axle = (lay.half_length_in * IN, 0.0, r)
    for which, sign in (("front", 1.0), ("rear", -1.0)):
        axis = "0 -1 0" if sign > 0 else "0 1 0"
        lo, hi = p.flipper_min_deg, p.flipper_max_deg
        lf = p.flipper_length_in * IN
        body.append(f'<body name="{which}_flipper" pos="{_f(sign * m_axle[0], 0, m_axle[2])}">')
        body.append(
            f'<joint name="{which}" type="hinge" axis="{axis}" range="{lo} {hi}" limited="true" '
            f'armature="{FLIPPER_ARMATURE}" solimplimit="{FLIPPER_STOP_SOLIMP}"/>'
        )
        izz_f = m_flip * lf**2 / 3.0
        body.append(
            f'<inertial pos="{_f(sign * lf / 2, 0, 0)}" mass="{m_flip:.6g}" '
            f'diaginertia="{_f(izz_f / 20, izz_f, izz_f)}"/>'
        )
        for side, y in (("L", lay.flipper_y_in), ("R", -lay.flipper_y_in)):
            body.append(
                f'<geom type="capsule" fromto="{_f(0, y * IN, 0, sign * lf, y * IN, 0)}" '
                f'size="{r * 0.6:.6g}" '
                'contype="0" conaffinity="0" rgba="0.15 0.15 0.15 0.5"/>'
            )
            tip = len(lay.flipper_wheels_in) - 1
            for j, d in enumerate(lay.flipper_wheels_in):
                name = f"{which[0]}{side}{j}"
                end = j == tip
                body.append(
                    _wheel(
                        name, (sign * d * IN, y * IN, 0.0), r if end else r - IDLER_SAG_IN * IN, end, scrub
                    )
                )
                acts.append(_servo(name, WHEEL_KV, BELT_RAMP_S))
        body.append("</body>")
        acts.append(_servo(which, FLIPPER_KV, FLIPPER_RAMP_S))
    body.append("</body>")
    return "\n".join(body), "\n".join(acts)


def _wheel(name: str, pos: tuple[float, float, float], r: float, floor: bool, scrub_nm: float) -> str:
    """A belt wheel: driven about its axle (y), and free to roll sideways about x against a
    Coulomb torque ``scrub_nm`` (the belt's lateral scrub, see LATERAL_SCRUB)."""
    return (
        f'<body name="{name}" pos="{_f(*pos)}">'
        f'<joint name="{name}_scrub" type="hinge" axis="1 0 0" frictionloss="{scrub_nm:.6g}" '
        f'armature="{SCRUB_ARMATURE}"/>'
        f'<joint name="{name}" type="hinge" axis="0 1 0" armature="{WHEEL_ARMATURE}"/>'
        f'<geom name="{name}" type="sphere" size="{r:.6g}" mass="{WHEEL_MASS_KG}" '
        f"{_ROBOT_FLOOR if floor else _ROBOT} "
        f'friction="{ROBOT_FRICTION}" rgba="0.1 0.1 0.1 1"/></body>'
    )


def _servo(joint: str, kv: float, ramp_s: float) -> str:
    """A velocity servo on a first-order ramp of its command (MuJoCo's filter dynamics), not
    force-limited: MuJoCo's implicit integrator treats an unclamped servo's damping implicitly
    (stable at any gain); a clamped one turns explicit and chatters at this step. Motor limits are
    judged as hazards from the servo force instead (docs/physics_world.md)."""
    return (
        f'<general name="{joint}" joint="{joint}" dyntype="filter" dynprm="{ramp_s}" gaintype="fixed" '
        f'gainprm="{kv}" biastype="affine" biasprm="0 0 {-kv}"/>'
    )


def world_mjcf(profile: PlatformProfile, flight: Flight) -> str:
    """The whole MJCF: options, the floor, the flight, the robot (placed later by qpos)."""
    lay = layout(profile)
    body, acts = robot_mjcf(profile, lay)
    stair = []
    for name, kind, pos, size, traction in flight.geoms():
        mu = f"{contact_friction(traction, profile):.6g}"
        stair.append(
            f'<geom name="{name}" type="{kind}" pos="{_f(*pos)}" size="{_f(*size)}" '
            + ('euler="90 0 0" ' if kind == "cylinder" else "")
            + f'friction="{mu}" {_WORLD} rgba="0.7 0.65 0.55 1"/>'
        )
    mu_floor = flight.options.floor_friction
    return f"""<mujoco model="andros_on_stairs">
<compiler angle="degree" autolimits="true"/>
<option timestep="{TIMESTEP_S}" integrator="implicitfast" iterations="{SOLVER_ITERATIONS}" ls_iterations="4"
        cone="{FRICTION_CONE}" gravity="0 0 -9.81"/>
<size memory="8M"/>
<default><geom solref="{CONTACT_TIMECONST_S} 1"/></default>
<visual><global offwidth="960" offheight="540"/></visual>
<worldbody>
<light pos="0 -3 4" dir="0 0.6 -0.8"/>
<geom name="floor" type="plane" size="0 0 0.1" friction="{mu_floor}" {_FLOOR} rgba="0.55 0.55 0.6 1"/>
{chr(10).join(stair)}
{body}
</worldbody>
<actuator>
{acts}
</actuator>
<sensor>
<rangefinder name="ir_front" site="ir_front"/>
<rangefinder name="ir_rear" site="ir_rear"/>
</sensor>
</mujoco>
"""
