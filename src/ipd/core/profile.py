"""Platform profiles: every number that belongs to a robot rather than to the algorithm.

The IPD is platform independent (thesis 3.1); a profile "applies" it to a platform. The Andros
numbers below come from the thesis where it gives them (sections cited) and are otherwise
engineering estimates for a Remotec Andros, marked as such.

Conventions used throughout the project:

* Lengths in inches, angles in degrees, times in seconds, unless a name says otherwise.
* Heading: compass degrees, 0..360, clockwise seen from above. A positive
  ``rotational_z_pct`` turns clockwise (heading increases), as JAUS's z-down vehicle frame has it.
* Flipper (auxiliary track) angle: degrees relative to the chassis deck line, 0 = flipper in line
  with the chassis, positive = flipper tip raised (front flipper pointing forward and up, rear
  flipper pointing backward and up), negative = tip lowered below the track contact line. The
  mechanical range is -65..+85 (thesis 2.1). A positive flipper rate command raises the tip.
* Stair frame (thesis appendix B): x along the flight axis (horizontal, positive up the flight),
  z up; the chassis pitch is positive nose-up.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class GP2D12Calibration:
    """Sharp GP2D12 range sensor through the TLC545 8-bit ADC (thesis fig. 4-1).

    distance_in = scale * adc ** exponent.
    """

    scale: float = 496.6
    exponent: float = -0.9
    adc_min: int = 1
    adc_max: int = 255
    range_min_in: float = 10 / 2.54  # 10 cm, datasheet
    range_max_in: float = 80 / 2.54  # 80 cm, datasheet
    update_hz: float = 31.25  # datasheet; sampled by the board at 20 Hz (thesis 2.3.1)


@dataclass(frozen=True, slots=True)
class DWTCalibration:
    """Draw-wire transducer on a flipper drum (thesis 2.3.2, Eq. 2-1).

    angle_from_bottom_stop = span_deg * (V - v_low) / (v_high - v_low); the flipper angle is
    that plus ``offset_deg`` (-65: the bottom stop sits 65 deg below the chassis line).
    ``v_low``/``v_high`` are the voltages observed at the stops (thesis 4.2): per robot, per track.
    """

    v_low: float = 0.62
    v_high: float = 4.41
    span_deg: float = 150.0
    offset_deg: float = -65.0
    vref: float = 5.0  # TLC545 reference; counts = V / vref * 255


@dataclass(frozen=True, slots=True)
class StairCounterTuning:
    """Stair counter parameters (thesis 2.3.1, 4.1.2).

    See ``ipd.core.stair_counter`` for the reading taken.
    """

    threshold: float = -0.2  # thesis 4.1.2, on d2; drawn on plots (the decision uses the fields below)
    median_window: int = 3
    # issue 3 (docs/stair_counter.md): a nosing is a maximum of the median-filtered ADC count that
    # the signal then falls ``prominence_counts`` below (hysteresis).
    prominence_counts: float = 5.0  # ~7 sd of the filtered noise; tools/measure_counter.py
    depth_frac: float = 0.0  # a nosing rises >= this share of the learned nosing-pocket swing
    level_frac: float = 0.6  # ... and peaks no lower than this share of the swing below the level
    trend_counts: float = 2.0  # the other sensor moving the wrong way by more: a reversal
    trend_accept_frac: float = 0.5  # at the wait's end, count only if it moved >= this x trend_counts
    # End of world (thesis 2.3.1): the level reading jumps by more than this (rise >= 6 in, issue 3).
    eow_jump_in: float = 2.5
    # A level beam's drop-off (docs/stair_counter.md rule 5): a jump of >= this within 2 samples of a
    # plateau of >= ``drop_steady_ticks`` steady samples (V flanks change <= ~1.4 in a sample).
    drop_in: float = 3.0
    drop_steady_ticks: int = 3


@dataclass(frozen=True, slots=True)
class StairEstimatorTuning:
    """The stair-position estimator's physical quantities (``ipd.core.stair_estimator``, issue 12).

    Each number is a property of the sensor, the robot or the building, in its own units; see
    docs/stair_counter.md, "The stair-position estimator", for the reason of each.
    """

    cell_in: float = 0.25  # grid spacing of the chassis position (a quarter of the 1-in sensor spacing)
    speed_bin_in_s: float = 2.0  # spacing of the speed hypotheses (a quarter of the top speed)
    # The GP2D12 through the TLC545 (thesis 2.3.1, fig. 4-1).
    ir_noise_counts: float = 1.0  # output noise sd (issue 12: 0.5-2 counts), plus 1/sqrt(12) quantisation
    spike_prob: float = 0.01  # a reading not of the surface (a spike, multipath): uniform over the range
    sample_age_s: float = 0.032  # a 31.25 Hz value is 0-32 ms old when polled at 20 Hz
    # The building: what the Set Behavior numbers do not say.
    texture_rms_in: float = 0.05  # carpet on treads and floors (issue 12's envelope)
    dimension_tol_in: float = 0.5  # rise and run come in whole inches: +-0.5 in
    overhang_tol_in: float = 1.25  # a square nosing projects up to 1.25 in past the riser (building codes)
    # The robot: where it rides and how it moves.
    # The contact line's height comes from the supports under the measured pose, so the sensor height
    # is a constant of the robot, unknown a priori over issue 3's 3-8 in, learnt on the level, then
    # drifting only by the tracks' sag as nosings pass under them.
    height_sd_in: float = 2.5  # sensor height above the contact line: profile ir_height_in +- this
    height_rate_in_s: float = 0.1  # ... drifting this fast (track sag: 0.1 in over a second)
    approach_in: float = 48.0  # the flight starts within this of the front axle (ahead, or under it)
    beyond_in: float = 80.0  # the grid runs this far past the flight's end (two chassis lengths)
    slip_frac: float = 0.15  # track odometry error: slip on nosings, plus the run rounded to an inch (5 %)
    command_tau_s: float = 0.1  # the tracks follow an effective command within this (kinematic link)
    free_tau_s: float = 0.5  # without a drive hint, the speed changes on this time scale
    slide_speed_in_s: float = 6.0  # a slide down the flight (traction lost) runs about this fast
    slide_rate_per_s: float = 0.05  # slides start this often while climbing (one per 20 s)
    slide_tau_s: float = 1.0  # ... and last about this long (a step or two at 6 in/s)
    # The TCM2 pitch (thesis 2.3.3): a known input of the pose, not a prediction.
    pitch_sd_deg: float = 1.0  # TCM2-20 accuracy on an incline
    pitch_resolution_deg: float = 0.1  # TCM2 output resolution: a saturated reading sits at the rail
    inclinometer_limit_deg: float = 20.0  # TCM2-20 tilt range: a reading saturates here
    pitch_hold_s: float = 0.25  # a pitch reading stands this long (5 samples of the TCM2's 20 Hz)
    # Spacing of the pitch hypotheses beyond a saturated reading: the 40 in plank rests on its highest
    # support, so a pitch off by half a step (0.5 deg) moves its far end by 40 sin(0.5 deg) = 0.35 in,
    # about a beam's noise at its 4-8 in ranges on a textured tread; a coarser grid misplaces the beams.
    pitch_step_deg: float = 1.0
    switch_prob: float = 0.6  # the reported count changes when another count is this likely


@dataclass(frozen=True, slots=True)
class FlipperPoses:
    """Named flipper angles the stair protocols ask for (thesis 3.2.4-3.2.7), in the flipper
    convention above (degrees relative to the chassis deck line, + = tip raised), derived from the
    stair pitch beta where the thesis says so. See docs/trees.md for the figure-by-figure reading.
    """

    catch_extra_deg: float = 15.0  # how far below the landing/stair plane "down to catch" reaches

    def angle_deg(self, name: str, beta_deg: float) -> float:
        """The angle of pose ``name`` for a flight of pitch ``beta_deg``."""
        table = {
            # chassis level on the approach floor: tip raised to meet the stair line (fig. 3-7a)
            "aligned_with_beta": beta_deg,
            # chassis level: in line with the deck, i.e. parallel to the ground (3.2.5 stage 1)
            "parallel_to_ground": 0.0,
            # chassis on the flight (pitched by beta): in line with the deck = along the stair line
            "parallel_with_stair_line": 0.0,
            # chassis pitched by beta, tip down to the plane it is about to meet (figs. 3-7c, 3-8a)
            "down_to_catch": -(beta_deg + self.catch_extra_deg),
            # descending: rear tips down to lift the rear onto the stair plane (fig. 3-8b)
            "rear_down_to_rotate": -beta_deg,
            # chassis nose-down on the flight: tip raised by beta = level with the floor ahead (3-8d)
            "parallel_to_ground_on_flight": beta_deg,
            # on the flight: in line with the deck (lower would dig into the nosings behind)
            "rear_horizontal": 0.0,
            # descending the last steps: tip raised by beta, clear of the nosings behind, so the rear
            # comes onto the floor off its main track, not by its flipper tip sliding off nosing 1
            "rear_clear_of_the_flight": beta_deg,
        }
        return table[name]


@dataclass(frozen=True, slots=True)
class PlatformProfile:
    """One robot: geometry, actuation limits, calibrations, tolerances and timeouts."""

    name: str = "andros"
    # Geometry (engineering estimates for an Andros; the thesis's fig. 2-2 dimensions are not in the text).
    chassis_length_in: float = 40.0  # main track length, front axle to rear axle
    track_radius_in: float = 3.0  # main track wheel radius
    flipper_length_in: float = 16.0  # axle to flipper tip
    flipper_min_deg: float = -65.0  # thesis 2.1
    flipper_max_deg: float = 85.0  # thesis 2.1
    # IR stair counter (thesis 2.3.1): front sensor ahead of the rear by 1 inch, beams perpendicular
    # to the chassis. Positions along the chassis from its centre, positive forward.
    ir_front_x_in: float = 14.0
    ir_sensor_offset_in: float = 1.0  # thesis 2.3.1
    ir_height_in: float = 4.0  # above the track contact line; envelope 3-8 in (issue 3)
    # Actuation (thesis 2.1, 2.2): the embedded controller accepts at most 5 Hz; commands act late.
    max_speed_in_s: float = 8.0  # at 100 % propulsive linear X
    max_turn_rate_deg_s: float = 30.0  # at 100 % propulsive rotational Z
    flipper_rate_deg_s: float = 20.0  # at 100 % flipper command
    link_rate_hz: float = 5.0  # thesis 2.1
    actuation_lag_s: float = 0.2  # thesis 5: the halt overshoot
    tick_hz: float = 20.0  # thesis 2.3.1: sensors polled at 20 Hz
    # Rigid-body figures for the physics world (hardware/sim/physics, issue 13). The thesis gives none;
    # all are engineering estimates for an Andros of this size, marked with their reasoning.
    mass_lb: float = 485.0  # Remotec's published weight of the ANDROS F6A class, arm stowed
    flipper_pair_mass_lb: float = 30.0  # one front or rear pair, belts and drums (estimate)
    com_height_in: float = 9.0  # above the track contact line: deck ~14 in tall, arm stowed on top
    com_forward_in: float = 0.0  # ahead of the contact line's centre (the kinematic world's C)
    track_gauge_in: float = 17.0  # main-track centre to centre; fig. 2-2 gives 28 in overall width
    flipper_outboard_in: float = 5.5  # flipper belt centre outboard of the main belt centre
    belly_clearance_in: float = 4.0  # chassis underside above the track contact line
    chassis_height_in: float = 10.0  # belly to deck
    chassis_width_in: float = 11.0  # between the main tracks
    # Drive force of one side's track motor at the belt: the 45 deg slope of thesis 2.1 needs
    # m g sin 45 / 2 = 763 N a side for 220 kg; 1.5x that for the lurch over a nosing.
    track_drive_force_n: float = 1150.0
    # Flipper gear motor: stands the whole robot on one pair of flipper tips (full weight at the
    # 16 in lever, 2158 N x 0.41 m, with 1.2x margin), a posture Andros operators use on obstacles.
    flipper_torque_limit_nm: float = 1050.0
    # Calibrations.
    gp2d12: GP2D12Calibration = field(default_factory=GP2D12Calibration)
    dwt_front: DWTCalibration = field(default_factory=DWTCalibration)
    dwt_rear: DWTCalibration = field(default_factory=DWTCalibration)
    stair_counter: StairCounterTuning = field(default_factory=StairCounterTuning)
    stair_estimator: StairEstimatorTuning = field(default_factory=StairEstimatorTuning)
    # Which stair counter Perception runs: "estimator" (issue 12) or "rules" (issue 3's rule pile,
    # still selectable and the fallback when the flight is not known). docs/stair_counter.md.
    counter: str = "estimator"
    flipper_poses: FlipperPoses = field(default_factory=FlipperPoses)  # thesis 3.2.4-3.2.7
    heading_median_window: int = 3  # thesis 2.3.3: 3 cycles, 0.15 s
    # The TCM2-20's biaxial electrolytic inclinometer (thesis 2.3.3) reads pitch and roll within
    # +-20 deg (the "-20" of the part number; the TCM2-50 reads +-50); beyond it the reading stays at
    # the limit (the device flags "inclinometer out of range"). A flight is 30-40 deg, so every pitch
    # trigger of the trees is capped by this (``ipd.trees.conditions.pitch_cap_deg``).
    inclinometer_range_deg: float = 20.0
    # Tolerances (thesis 3.2.4, 3.2.5, 4.2, 4.3).
    track_tolerance_deg: float = 1.0
    heading_tolerance_deg: float = 4.0
    skew_tolerance_deg: float = 6.0  # thesis 3.2.5: rotation stops under 6 deg
    # Sensor timeouts: silent longer than this -> safe stop and Failure (issue 6).
    ir_timeout_s: float = 0.25
    dwt_timeout_s: float = 0.25
    compass_timeout_s: float = 0.25
    # Tele-operation watchdog: a Set Wrench Effort lapses this long after the last one, so an OCU
    # that stops talking (link lost, client crashed) brings the robot to a stop. OCUs stream the
    # wrench faster than this (`ipd send wrench --hold`, `ipd ocu` resend it every 0.5 s).
    teleop_timeout_s: float = 1.0

    @property
    def critical_length_in(self) -> float:
        """1.5 x robot length (thesis 3.2.6): shorter flights get protocol 1."""
        return 1.5 * self.chassis_length_in

    @property
    def tick_s(self) -> float:
        return 1.0 / self.tick_hz

    @property
    def ir_rear_x_in(self) -> float:
        return self.ir_front_x_in - self.ir_sensor_offset_in


ANDROS = PlatformProfile()

PROFILES: dict[str, PlatformProfile] = {"andros": ANDROS}
