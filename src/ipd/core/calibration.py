"""Sensor calibrations, one home each: GP2D12 counts <-> inches, DWT volts <-> flipper degrees, ADC volts."""

from __future__ import annotations

from ipd.core.profile import DWTCalibration, GP2D12Calibration

ADC_FULL_SCALE = 255  # TLC545: 8 bits


def gp2d12_distance_in(adc: int | float, cal: GP2D12Calibration) -> float:
    """distance_in = 496.6 * adc^-0.9 (thesis fig. 4-1). Counts below 1 are taken as 1."""
    return cal.scale * max(float(adc), 1.0) ** cal.exponent


def gp2d12_adc(distance_in: float, cal: GP2D12Calibration) -> float:
    """Inverse of :func:`gp2d12_distance_in`, unquantised and unclamped."""
    return (max(distance_in, 1e-6) / cal.scale) ** (1.0 / cal.exponent)


def dwt_angle_deg(volts: float, cal: DWTCalibration) -> float:
    """Eq. 2-1 of thesis 2.3.2: linear between V_low (bottom stop) and V_high (top stop), then the offset."""
    return cal.span_deg * (volts - cal.v_low) / (cal.v_high - cal.v_low) + cal.offset_deg


def dwt_volts(angle_deg: float, cal: DWTCalibration) -> float:
    """Inverse of :func:`dwt_angle_deg`."""
    return cal.v_low + (angle_deg - cal.offset_deg) * (cal.v_high - cal.v_low) / cal.span_deg


def adc_to_volts(counts: int, vref: float = 5.0) -> float:
    return counts * vref / ADC_FULL_SCALE


def volts_to_adc(volts: float, vref: float = 5.0) -> int:
    return max(0, min(ADC_FULL_SCALE, round(volts / vref * ADC_FULL_SCALE)))
