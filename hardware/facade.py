"""``SerialHardware``: the real devices behind the ``Hardware`` interface the 20 Hz tick calls.

``read(t)`` drains whatever each port has (never waits), keeps the newest sample of each device and
when it arrived (on the caller's clock), and returns one ``SensorFrame``: a value that did not
arrive this tick keeps its last reading and is flagged by its ``*_age_s``, never passed off as new.
Device trouble (a closed port, bad checksums, lost frames) shows in ``faults`` for that tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ipd.core.calibration import adc_to_volts, dwt_angle_deg, gp2d12_distance_in
from ipd.core.frames import NEVER, ActuatorCommand, SensorFrame
from ipd.core.profile import ANDROS, PlatformProfile
from ipd.hardware.andros_link import AndrosLink
from ipd.hardware.compass import TCM2Compass
from ipd.hardware.sensor_board import SensorBoard

RECONNECT_S = 1.0  # how often a lost port is tried again


@dataclass(frozen=True, slots=True)
class SerialConfig:
    """Port paths (``None``: device absent) and the platform profile for the calibrations."""

    compass_port: str | None = None
    board_port: str | None = None
    andros_port: str | None = None
    profile: PlatformProfile = ANDROS

    @classmethod
    def from_dict(cls, d: dict, profiles: dict[str, PlatformProfile] | None = None) -> SerialConfig:
        from ipd.core.profile import PROFILES

        table = profiles or PROFILES
        return cls(
            d.get("compass"), d.get("sensor_board"), d.get("andros"), table[d.get("profile", "andros")]
        )


class SerialHardware:
    def __init__(self, config: SerialConfig) -> None:
        self.config = config
        self.profile = config.profile
        self.compass = TCM2Compass(config.compass_port) if config.compass_port else None
        self.board = SensorBoard(config.board_port) if config.board_port else None
        self.andros = (
            AndrosLink(config.andros_port, rate_hz=self.profile.link_rate_hz) if config.andros_port else None
        )
        if self.compass:
            self.compass.start()
        if self.andros:
            self.andros.start()
        self._board_t = -math.inf
        self._compass_t = -math.inf
        self._counts_seen: dict[str, int] = {}
        self._reconnect_t = -math.inf

    def _reconnect(self, t: float) -> None:
        """A port lost to a vanished device is reopened at most once a second (on the caller's clock);
        the compass gets its start commands and the Andros link its init string again. The controller
        stays in Failure until Reset: reconnecting only makes the device available again."""
        lost = [d for d in (self.board, self.compass, self.andros) if d is not None and d.port.closed_fault]
        if not lost or t - self._reconnect_t < RECONNECT_S:
            return
        self._reconnect_t = t
        for dev in lost:
            if not dev.port.reopen():
                continue
            if dev is self.compass:
                self.compass.start()
            elif dev is self.andros:
                self.andros.restart()

    def read(self, t: float) -> SensorFrame:
        p = self.profile
        self._reconnect(t)
        faults: list[str] = []
        board_new = compass_new = False
        if self.board:
            board_new = bool(self.board.poll())
            faults += self.board.faults + self._new_errors("sensor_board", self.board.decoder.counts)
        if self.compass:
            compass_new = bool(self.compass.poll())
            faults += self.compass.faults + self._new_errors("compass", self.compass.decoder.counts)
        if self.andros:
            faults += self.andros.faults
        if board_new:
            self._board_t = t
        if compass_new:
            self._compass_t = t
        b = self.board.latest if self.board else None
        c = self.compass.latest if self.compass else None
        board_age = t - self._board_t if b else NEVER
        kw: dict = {}
        if b is not None:
            dwt_f, dwt_r = (
                adc_to_volts(b.dwt_front, p.dwt_front.vref),
                adc_to_volts(b.dwt_rear, p.dwt_rear.vref),
            )
            kw = {
                "ir_front_adc": b.ir_front,
                "ir_rear_adc": b.ir_rear,
                "ir_front_in": gp2d12_distance_in(b.ir_front, p.gp2d12),
                "ir_rear_in": gp2d12_distance_in(b.ir_rear, p.gp2d12),
                "dwt_front_v": dwt_f,
                "dwt_rear_v": dwt_r,
                "track_front_deg": dwt_angle_deg(dwt_f, p.dwt_front),
                "track_rear_deg": dwt_angle_deg(dwt_r, p.dwt_rear),
            }
        if c is not None:
            kw |= {"heading_deg": c.heading_deg, "pitch_deg": c.pitch_deg, "roll_deg": c.roll_deg}
            if c.error_code and c.error_code != "000":
                faults.append(f"compass:E{c.error_code}")
        return SensorFrame(
            t,
            ir_age_s=board_age,
            dwt_age_s=board_age,
            compass_age_s=t - self._compass_t if c else NEVER,
            faults=tuple(faults),
            **kw,
        )

    def _new_errors(self, device: str, counts: dict[str, int]) -> tuple[str, ...]:
        out = []
        for kind, n in counts.items():
            if kind == "ok":
                continue
            key = f"{device}:{kind}"
            if n > self._counts_seen.get(key, 0):
                out.append(key)
                self._counts_seen[key] = n
        return tuple(out)

    def write(self, command: ActuatorCommand, t: float) -> None:
        if self.andros:
            self.andros.write(command, t)

    def close(self) -> None:
        for dev in (self.andros, self.compass, self.board):
            if dev:
                dev.close()
