"""The paper's eight weathers as appearance parameters (CARLA presets), rendered by sensors.

Train: ClearNoon, WetNoon, HardRainNoon, ClearSunset. Test: SoftRainSunset, WetSunset,
CloudyNoon, MidRainSunset. Values follow CARLA's presets (sun altitude, cloudiness,
precipitation, wetness, fog) on CARLA's 0-100 scales.
"""

from __future__ import annotations

from dataclasses import dataclass

from benchmark.sim.town import TownError, unknown


@dataclass(frozen=True)
class Weather:
    name: str
    sun_altitude: float  # degrees above the horizon
    cloudiness: float  # 0-100
    precipitation: float  # 0-100, rain streaks
    wetness: float  # 0-100, darker reflective road
    fog_density: float  # 0-100
    split: str  # "train" or "test"


WEATHERS: dict[str, Weather] = {w.name: w for w in (
    Weather("ClearNoon", 75.0, 5.0, 0.0, 0.0, 2.0, "train"),
    Weather("WetNoon", 75.0, 5.0, 0.0, 50.0, 3.0, "train"),
    Weather("HardRainNoon", 75.0, 90.0, 60.0, 100.0, 7.0, "train"),
    Weather("ClearSunset", 15.0, 5.0, 0.0, 0.0, 2.0, "train"),
    Weather("SoftRainSunset", 15.0, 60.0, 30.0, 50.0, 5.0, "test"),
    Weather("WetSunset", 15.0, 5.0, 0.0, 50.0, 2.0, "test"),
    Weather("CloudyNoon", 75.0, 60.0, 0.0, 0.0, 3.0, "test"),
    Weather("MidRainSunset", 15.0, 60.0, 60.0, 60.0, 5.0, "test"),
)}
TRAIN_WEATHERS = tuple(n for n, w in WEATHERS.items() if w.split == "train")
TEST_WEATHERS = tuple(n for n, w in WEATHERS.items() if w.split == "test")


def get_weather(name: str) -> Weather:
    if name not in WEATHERS:
        raise TownError(unknown("weather", name, list(WEATHERS)))
    return WEATHERS[name]
