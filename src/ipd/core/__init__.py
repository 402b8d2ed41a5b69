"""The domain core: the platform profile, frames, calibration, filters, stair perception,
fuzzy sets, stair geometry and control laws. Pure: no I/O, imports nothing above it."""
