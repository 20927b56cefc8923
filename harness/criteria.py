"""The pass criteria: one table that the scenario parser reads `[criteria]` with, the judge
evaluates, and the report and docs name. A criterion is a bound on a metric (`upper`: the
measured value must not exceed it), a flag asking for something (`flag`: true asks, false asks
nothing), or a setting of the run that is not itself judged (`setting`).

To add a criterion: one `Criterion` row here (and the metric in judge.compute_metrics); the
parser accepts it, the judge evaluates it, the report prints it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Literal

Value = float | int | bool | None
Check = Callable[[Mapping[str, object]], tuple[object, str, bool, str]]


@dataclass(frozen=True)
class Criterion:
    name: str
    kind: Literal["upper", "flag", "setting"]
    doc: str
    default: Value = None
    metric: str | None = None  # the metric an `upper` bound applies to
    integer: bool = False  # an `upper` bound given as a whole number (a count)
    # A flag's check over the metrics: (measured, bound text, passed, detail).
    check: Check | None = None


def _aliasing_detail(a: object) -> str:
    if not isinstance(a, dict):
        return ""
    return f"heading off by {a['multiple_of_alpha']} x alpha from t={a['t_s']:.2f}s"


def collision_text(c: Mapping[str, object]) -> str:
    """A collision in words: what was hit first and when, and how deep the vehicle went in."""
    text = f"{c.get('what')} at t={float(c.get('t', 0.0)):.2f}s"  # type: ignore[arg-type]
    deepest = c.get("deepest")
    if isinstance(deepest, Mapping):
        text += (f", {float(deepest['penetration_m']):.3f} m deep into {deepest['what']} "  # type: ignore[arg-type]
                 f"at t={float(deepest['t']):.2f}s")  # type: ignore[arg-type]
    speed = c.get("speed_mps")
    if isinstance(speed, int | float):
        text += f", hit at {speed:.2f} m/s"
    return text


def _no_collision(m: Mapping[str, object]) -> tuple[object, str, bool, str]:
    hits = list(m["collisions"])  # type: ignore[call-overload]
    return len(hits), "== 0", not hits, "; ".join(collision_text(c) for c in hits)


def _must_land(m: Mapping[str, object]) -> tuple[object, str, bool, str]:
    ok = bool(m["landed"] and m["disarmed"])
    return f"landed={m['landed']} disarmed={m['disarmed']}", "both", ok, ""


def _must_complete(m: Mapping[str, object]) -> tuple[object, str, bool, str]:
    n, total = m["waypoints_reached"], m["waypoints_total"]
    return f"{n}/{total}", f"{total}/{total}", n == total, ""


def _no_aliasing(m: Mapping[str, object]) -> tuple[object, str, bool, str]:
    a = m["aliasing"]
    return "none" if a is None else "aliased", "none", a is None, _aliasing_detail(a)


def _expect_aliasing(m: Mapping[str, object]) -> tuple[object, str, bool, str]:
    a = m["aliasing"]
    return "none" if a is None else "aliased", "aliased", a is not None, _aliasing_detail(a)


# In the order the verdict lists them.
TABLE: tuple[Criterion, ...] = (
    Criterion("ate_rmse_m", "upper", "ATE RMSE after origin alignment (m)", metric="ate_rmse_m"),
    Criterion("ate_max_m", "upper", "largest ATE after origin alignment (m)", metric="ate_max_m"),
    Criterion("heading_rmse_deg", "upper", "heading error RMSE (deg)", metric="heading_rmse_deg"),
    Criterion("heading_max_deg", "upper", "largest heading error (deg)", metric="heading_max_deg"),
    Criterion("height_rmse_m", "upper", "height error RMSE in flight (m)", metric="height_rmse_m"),
    Criterion("tracking_rmse_m", "upper", "cross-track error RMSE of the true path (m)",
              metric="tracking_rmse_m"),
    Criterion("tracking_max_m", "upper", "largest cross-track error of the true path (m)",
              metric="tracking_max_m"),
    Criterion("landing_error_m", "upper",
              "largest horizontal distance from the last waypoint while landing, touchdown "
              "included (m)", metric="landing_error_m"),
    Criterion("yaw_error_max_deg", "upper",
              "largest error of the yaw held at a waypoint against the yaw it commands (deg)",
              metric="yaw_error_max_deg"),
    Criterion("stamp_error_max_ms", "upper",
              "largest error of an estimate's time stamp against its scan's acquisition (ms)",
              metric="stamp_error_max_ms"),
    Criterion("hold_within_s", "upper", "after the first fault, the vehicle holds within (s)",
              metric="hold_after_s"),
    Criterion("land_within_s", "upper", "after the first fault, the vehicle lands within (s)",
              metric="land_after_s"),
    Criterion("golden_tolerance_m", "setting",
              "how far the trajectories may stray from the golden run's (m)"),
    Criterion("must_land", "flag", "ends landed and disarmed", default=True, check=_must_land),
    Criterion("no_collision", "flag", "never touches a wall, box, pillar or the floor too fast",
              default=True, check=_no_collision),
    Criterion("max_stalls", "upper", "lockstep stalls (scans the navigator did not answer in time)",
              metric="stalls", integer=True),
    Criterion("must_complete", "flag", "every waypoint reached, in order (within 0.5 m)",
              default=False, check=_must_complete),
    Criterion("no_aliasing", "flag", "no heading error sitting at a multiple of alpha",
              default=False, check=_no_aliasing),
    Criterion("expect_aliasing", "flag",
              "the opposite, for scenarios that probe the alpha/2 limit", default=False,
              check=_expect_aliasing),
    Criterion("may_abort", "setting",
              "a fatal fault: the navigator may end non-zero once landed and disarmed",
              default=False),
)
BY_NAME: dict[str, Criterion] = {c.name: c for c in TABLE}


@dataclass(frozen=True)
class Criteria:
    """A scenario's criteria: a value for every row of the table (its default where not given)."""

    values: tuple[tuple[str, Value], ...] = tuple((c.name, c.default) for c in TABLE)

    @classmethod
    def of(cls, given: Mapping[str, Value]) -> Criteria:
        unknown = set(given) - set(BY_NAME)
        if unknown:
            raise KeyError(f"unknown criterion {sorted(unknown)[0]!r}")
        return cls(tuple((c.name, given.get(c.name, c.default)) for c in TABLE))

    def get(self, name: str) -> Value:
        return dict(self.values)[name]

    def __getattr__(self, name: str) -> Value:
        # `criteria.ate_rmse_m` reads the table's row of that name.
        if name in BY_NAME:
            return self.get(name)
        raise AttributeError(name)

    @property
    def may_abort(self) -> bool:
        return bool(self.get("may_abort"))

    @property
    def golden_tolerance_m(self) -> float | None:
        v = self.get("golden_tolerance_m")
        return None if v is None else float(v)

    def judged(self) -> dict[str, float | int | bool]:
        """The criteria that ask for something: bounds given, flags set; settings left out."""
        return {name: v for name, v in self.values
                if BY_NAME[name].kind != "setting" and v is not None and v is not False}
