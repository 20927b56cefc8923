"""Per-model tables: what a UTM-30LX, URG-04LX and URG-04LX-UG01 say and how they behave, and
the Ethernet UTM-30LX-EW and UST-10LX (their strings are mostly INFERRED, see below).

Every string is the real device's (docs/SCIP.md section 3, VERIFIED from captures), every number is
the PP table or docs/SCIP.md section 5. A custom scanner is one more `ScannerModel`, built with
`ScannerModel.from_pp` from any PP table.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

# Commands every SCIP 2.0 model here answers (docs/SCIP.md 2; ME/GE are UTM-only, 2.12).
BASE_COMMANDS = frozenset(
    {"VV", "PP", "II", "BM", "QT", "RS", "TM", "SS", "CR", "HS", "GD", "GS", "MD", "MS"}
)


@dataclass(frozen=True)
class RangeNoise:
    """Gaussian range noise: `sigma_near_m` up to `knee_m`, then `sigma_far_m` absolute, or
    `far_fraction` of the range when that is set (docs/SCIP.md 5 and the data sheets)."""

    knee_m: float
    sigma_near_m: float
    sigma_far_m: float = 0.0
    far_fraction: float = 0.0


@dataclass(frozen=True)
class ErrorCodes:
    """Range values that stand for a failed measurement (docs/SCIP.md 5, "Error codes")."""

    no_return: int
    too_near: int
    out_of_range: int
    weak: int
    unmeasurable: int  # a step outside AMIN..AMAX


@dataclass(frozen=True)
class ScannerModel:
    name: str
    vv: tuple[tuple[str, str], ...]  # VEND PROD FIRM PROT SERI, in order
    modl: str
    dmin: int  # mm
    dmax: int  # mm
    ares: int  # steps per revolution
    amin: int
    amax: int
    afrt: int
    scan_rpm: int
    last_step: int  # highest step a G/M command may name ("Step D", docs/SCIP.md 5)
    scsp_default: str  # II SCSP text at the standard speed
    mesm: str  # II MESM while measuring
    sbps_usb: str | None  # II SBPS text of a USB-only link; None: the RS-232 rate is shown
    stat_ok: str
    noise: RangeNoise
    errors: ErrorCodes
    commands: frozenset[str]
    starts_scip11: bool = False
    cr_supported: bool = True  # "UTM-30LX is not compatible to this command" (docs/SCIP.md 2.8)
    hs_supported: bool = True  # URG-04LX before firmware 3.2.00: no HS (docs/SCIP.md 2.9)
    bitrates: frozenset[int] = frozenset({19200, 38400, 57600, 115200, 250000, 500000, 750000})
    default_bitrate: int = 115200
    # II MESM per state (idle, single scan, streaming) on models that report the state there
    # (the Ethernet ones); None: `mesm` while the laser is on, IDLE while it is off.
    mesm_by_state: tuple[str, str, str] | None = None
    # What `%ST` (the UST series' sensor-state command) needs; False: it answers 0E.
    ethernet: bool = False

    @property
    def period_s(self) -> float:
        """One revolution (one scan) in seconds: 25 ms at 2400 rpm, 100 ms at 600 rpm."""
        return 60.0 / self.scan_rpm

    @property
    def pp(self) -> tuple[tuple[str, str], ...]:
        """The PP fields in the order the device sends them (docs/SCIP.md 2.2)."""
        return (
            ("MODL", self.modl),
            ("DMIN", str(self.dmin)),
            ("DMAX", str(self.dmax)),
            ("ARES", str(self.ares)),
            ("AMIN", str(self.amin)),
            ("AMAX", str(self.amax)),
            ("AFRT", str(self.afrt)),
            ("SCAN", str(self.scan_rpm)),
        )

    def sbps(self, bitrate: int) -> str:
        if self.sbps_usb is not None:
            return self.sbps_usb
        suffix = "<-Default setting by user" if bitrate == self.default_bitrate else ""
        return f"{bitrate}[bps]{suffix}"

    @classmethod
    def from_pp(
        cls,
        pp: Mapping[str, str],
        *,
        base: ScannerModel | None = None,
        name: str | None = None,
        last_step: int | None = None,
    ) -> ScannerModel:
        """A custom model from a PP table (MODL DMIN DMAX ARES AMIN AMAX AFRT SCAN); strings,
        noise and behaviour not in PP come from `base` (default: the UTM-30LX). The highest
        step a command may name is AMAX unless `last_step` says otherwise."""
        base = base or UTM_30LX
        amax = int(pp["AMAX"])
        return dataclasses.replace(
            base,
            name=name or pp.get("MODL", base.name),
            modl=pp.get("MODL", base.modl),
            dmin=int(pp["DMIN"]),
            dmax=int(pp["DMAX"]),
            ares=int(pp["ARES"]),
            amin=int(pp["AMIN"]),
            amax=amax,
            afrt=int(pp["AFRT"]),
            scan_rpm=int(pp["SCAN"]),
            last_step=amax if last_step is None else last_step,
            scsp_default=f"Initial({int(pp['SCAN'])}[rpm])<-Default setting by user",
        )


_VEND = ("VEND", "Hokuyo Automatic Co.,Ltd.")

UTM_30LX = ScannerModel(
    name="UTM-30LX",
    vv=(
        _VEND,
        ("PROD", "SOKUIKI Sensor TOP-URG UTM-30LX"),
        ("FIRM", "P.1.05(17/Apr./2009)"),
        ("PROT", "SCIP 2.0"),
        ("SERI", "00903971"),
    ),
    modl="UTM-30LX(Hokuyo Automatic Co.,Ltd.)",
    dmin=23,
    dmax=60000,
    ares=1440,
    amin=0,
    amax=1080,
    afrt=540,
    scan_rpm=2400,
    last_step=1080,
    scsp_default="Initial(2400[rpm])<-Default setting by user",
    mesm="CLASSIC",
    sbps_usb="USB Full Speed",
    stat_ok="Sensor works well.",
    noise=RangeNoise(knee_m=10.0, sigma_near_m=0.030, sigma_far_m=0.050),
    # 1 no object, 2 too near, 4 out of range; a weak return is "5 other" (docs/SCIP.md 5).
    errors=ErrorCodes(no_return=1, too_near=2, out_of_range=4, weak=5, unmeasurable=5),
    commands=BASE_COMMANDS | {"ME", "GE"},
    cr_supported=False,
)

URG_04LX = ScannerModel(
    name="URG-04LX",
    vv=(
        _VEND,
        ("PROD", "SOKUIKI Sensor URG-04LX"),
        ("FIRM", "3.1.04(02/Aug./2007)"),
        ("PROT", "SCIP 2.0"),
        ("SERI", "H0706400"),
    ),
    modl="URG-04LX(Hokuyo Automatic Co.,Ltd.)",
    dmin=20,
    dmax=5600,
    ares=1024,
    amin=44,
    amax=725,
    afrt=384,
    scan_rpm=600,
    last_step=768,
    scsp_default="Initial(600[rpm])<-Default setting by user",
    mesm="CLASSIC",
    sbps_usb=None,  # also has RS-232: II shows the rate (docs/SCIP.md 3.2)
    stat_ok="Sensor works well.",
    noise=RangeNoise(knee_m=1.0, sigma_near_m=0.010, far_fraction=0.01),
    # 0 no echo ("possibly at 22 m"), 1 low intensity, 6 others, 19 non-measurable step.
    errors=ErrorCodes(no_return=0, too_near=6, out_of_range=0, weak=1, unmeasurable=19),
    commands=BASE_COMMANDS,
    starts_scip11=True,
    hs_supported=False,  # firmware 3.1.04 < 3.2.00
    bitrates=frozenset({19200, 38400, 57600, 115200}),
    default_bitrate=19200,
)

URG_04LX_UG01 = dataclasses.replace(
    URG_04LX,
    name="URG-04LX-UG01",
    vv=(
        _VEND,
        ("PROD", "SOKUIKI Sensor URG-04LX-UG01(Simple-URG)"),
        ("FIRM", "3.4.03(17/Dec./2012)"),
        ("PROT", "SCIP 2.0"),
        ("SERI", "H1510998"),
    ),
    modl="URG-04LX-UG01(Simple-URG)(Hokuyo Automatic Co.,Ltd.)",
    sbps_usb="USB Full Speed",  # USB only; the UG01 II reply is UNVERIFIED (docs/SCIP.md 3.3)
    starts_scip11=False,  # answers SCIP2.0 with 0Ee
    hs_supported=True,
    bitrates=frozenset({19200, 38400, 57600, 115200}),
    default_bitrate=115200,
)

# --- the Ethernet models (SCIP over TCP, port 10940; docs/WIRING.md 3) ---------------------------
# Sources: seqsense/urg_stamped's urg_sim [SIM] (modelled on these two), the UST drivers
# `hokuyolx` [LX] and Hokuyo's urg_node2, and public clients' test fixtures (PP lines). No byte
# capture of either device was found: every string below not marked otherwise is INFERRED.

UTM_30LX_EW = dataclasses.replace(
    UTM_30LX,
    name="UTM-30LX-EW",
    vv=(
        _VEND,  # INFERRED: [SIM] writes "Co., Ltd." with a space; the USB models have none
        ("PROD", "SOKUIKI Sensor TOP-URG UTM-30LX-EW"),  # INFERRED from the USB model's form
        ("FIRM", "1.1.0(2011-09-30)"),  # [SIM]'s "1.1.0 (2011-09-30)" without the space,
        # which urg_library would cut the version at (docs/SCIP.md 6.1)
        ("PROT", "SCIP 2.2"),  # [SIM]
        ("SERI", "H1010101"),  # INFERRED: any unit's number
    ),
    modl="UTM-30LX-EW",  # [SIM], CersioSim (docs/SCIP.md 3.1); PP otherwise the UTM-30LX's
    mesm_by_state=("000 Idle", "003 Single_scan", "004 Multi_scan"),  # [SIM]
    sbps_usb="Ethernet 100 [Mbps]",  # [SIM]
    stat_ok="Stable 000 no error.",  # [SIM]; urg_library's urg_is_stable accepts it
    commands=UTM_30LX.commands | {"RB"},
    ethernet=True,
)

UST_10LX = dataclasses.replace(
    UTM_30LX,
    name="UST-10LX",
    vv=(
        _VEND,  # INFERRED
        ("PROD", "SOKUIKI Sensor UST-10LX"),  # INFERRED
        ("FIRM", "1.3.0(2014-10-01)"),  # INFERRED
        ("PROT", "SCIP 2.2"),  # [SIM]
        ("SERI", "H1420010"),  # INFERRED
    ),
    # PP: [LX]'s defaults and several clients' fixtures agree on 20, 30000, 1440, 0, 1080, 540,
    # 2400 (40 Hz).
    modl="UST-10LX",
    dmin=20,
    dmax=30000,
    noise=RangeNoise(knee_m=10.0, sigma_near_m=0.040, sigma_far_m=0.040),  # data sheet +-40 mm
    mesm_by_state=("Measuring by Sensitive Mode",) * 3,  # [SIM]
    sbps_usb="Ethernet 100 [Mbps]",  # [SIM]
    stat_ok="sensor is working normally",  # [SIM]; urg_is_stable accepts it
    commands=UTM_30LX.commands | {"RB", "%ST"},  # %ST: [LX] forces standby with it
    ethernet=True,
)

MODELS: dict[str, ScannerModel] = {
    m.name: m for m in (UTM_30LX, URG_04LX, URG_04LX_UG01, UTM_30LX_EW, UST_10LX)
}


def model_named(name: str) -> ScannerModel:
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}: expected one of {', '.join(MODELS)}") from None
