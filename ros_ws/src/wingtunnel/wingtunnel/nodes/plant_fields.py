"""Plant parameters another node needs too, defined once: the stopper's supervisor takes its laser sample
rate and its stopper's travel time from the plant's (a session hands both nodes the same values)."""

from __future__ import annotations

from wingtunnel.config.schema import Field

__all__ = ["SENSOR_PERIOD_NS", "STOPPER_TRAVEL_TIME_S"]

SENSOR_PERIOD_NS = Field("sensor_period_ns", int, 1_000_000, ge=100_000, le=100_000_000,
                         doc="laser sample period")
STOPPER_TRAVEL_TIME_S = Field("stopper_travel_time_s", float, 0.1, gt=0, le=10,
                              doc="full stroke time of the stopper mass")
