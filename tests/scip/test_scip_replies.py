"""Byte-exact VV/PP/II replies of each model (docs/SCIP.md 3) and the SCIP 1.1 start (4)."""

import pytest

UTM_VV = (
    b"VV\n00P\n"
    b"VEND:Hokuyo Automatic Co.,Ltd.;[\n"
    b"PROD:SOKUIKI Sensor TOP-URG UTM-30LX;P\n"
    b"FIRM:P.1.05(17/Apr./2009);M\n"
    b"PROT:SCIP 2.0;N\n"
    b"SERI:00903971;:\n\n"
)
UTM_PP = (
    b"PP\n00P\n"
    b"MODL:UTM-30LX(Hokuyo Automatic Co.,Ltd.);U\n"
    b"DMIN:23;7\nDMAX:60000;J\nARES:1440;^\nAMIN:0;?\nAMAX:1080;Z\nAFRT:540;0\nSCAN:2400;U\n\n"
)
UTM_II = (
    b"II\n00P\n"
    b"MODL:UTM-30LX(Hokuyo Automatic Co.,Ltd.);U\n"
    b"LASR:ON;9\n"
    b"SCSP:Initial(2400[rpm])<-Default setting by user;1\n"
    b"MESM:CLASSIC;^\n"
    b"SBPS:USB Full Speed;P\n"
    b"TIME:4991D0;d\n"
    b"STAT:Sensor works well.;8\n\n"
)
URG_VV = (
    b"VV\n00P\n"
    b"VEND:Hokuyo Automatic Co.,Ltd.;[\n"
    b"PROD:SOKUIKI Sensor URG-04LX;[\n"
    b"FIRM:3.1.04(02/Aug./2007);a\n"
    b"PROT:SCIP 2.0;N\n"
    b"SERI:H0706400;F\n\n"
)
URG_PP = (
    b"PP\n00P\n"
    b"MODL:URG-04LX(Hokuyo Automatic Co.,Ltd.);N\n"
    b"DMIN:20;4\nDMAX:5600;_\nARES:1024;\\\nAMIN:44;7\nAMAX:725;o\nAFRT:384;6\nSCAN:600;e\n\n"
)
URG_II = (
    b"II\n00P\n"
    b"MODL:URG-04LX(Hokuyo Automatic Co.,Ltd.);N\n"
    b"LASR:ON;9\n"
    b"SCSP:Initial(600[rpm])<-Default setting by user;A\n"
    b"MESM:CLASSIC;^\n"
    b"SBPS:19200[bps]<-Default setting by user;A\n"
    b"TIME:6A5404;]\n"
    b"STAT:Sensor works well.;8\n\n"
)
UG01_VV = (
    b"VV\n00P\n"
    b"VEND:Hokuyo Automatic Co.,Ltd.;[\n"
    b"PROD:SOKUIKI Sensor URG-04LX-UG01(Simple-URG);[\n"
    b"FIRM:3.4.03(17/Dec./2012);T\n"
    b"PROT:SCIP 2.0;N\n"
    b"SERI:H1510998;V\n\n"
)
UG01_PP = URG_PP.replace(
    b"MODL:URG-04LX(Hokuyo Automatic Co.,Ltd.);N",
    b"MODL:URG-04LX-UG01(Simple-URG)(Hokuyo Automatic Co.,Ltd.);N",
)


def test_utm_replies_and_sizes(offline):
    o = offline("UTM-30LX", time_offset_ms=0x4991D0)  # the captured II TIME
    assert o.ask(b"VV") == UTM_VV and len(UTM_VV) == 140
    assert o.ask(b"PP") == UTM_PP and len(UTM_PP) == 130
    assert o.ask(b"BM") == b"BM\n00P\n\n"
    assert o.ask(b"II") == UTM_II and len(UTM_II) == 189


def test_urg_replies_after_switching_to_scip2(offline):
    o = offline("URG-04LX", time_offset_ms=0x6A5404)
    assert o.ask(b"SCIP2.0") == b"SCIP2.0\n0\n\n"
    assert o.ask(b"VV") == URG_VV
    assert o.ask(b"PP") == URG_PP
    o.ask(b"BM")
    assert o.ask(b"II") == URG_II


def test_ug01_replies(offline):
    o = offline("URG-04LX-UG01")
    assert o.ask(b"SCIP2.0") == b"SCIP2.0\n0Ee\n\n"  # the real UG01's answer (docs/SCIP.md 1.4)
    assert o.ask(b"VV") == UG01_VV
    assert o.ask(b"PP") == UG01_PP


def test_idle_ii_says_laser_off(offline):
    o = offline("URG-04LX", time_offset_ms=0x081615)
    o.ask(b"SCIP2.0")
    ii = o.ask(b"II")
    assert b"\nLASR:OFF;7\n" in ii and b"\nMESM:IDLE;:\n" in ii and b"\nTIME:081615;N\n" in ii


@pytest.mark.parametrize("cmd", [b"QT", b"VV", b"PP", b"II", b"BM", b"GD0044072501", b"XX"])
def test_scip11_answers_e(offline, cmd):
    o = offline("URG-04LX")
    assert o.ask(cmd) == cmd + b"\nE\n\n"
    assert o.dev.scip_version == "1.1"


def test_scip11_switch_then_scip2_rejects_it(offline):
    o = offline("URG-04LX")
    assert o.ask(b"SCIP2.0") == b"SCIP2.0\n0\n\n"
    assert o.dev.scip_version == "2.0"
    assert o.ask(b"SCIP2.0") == b"SCIP2.0\n0Ee\n\n"


def test_scip11_version_reply_has_no_sums(offline):
    o = offline("URG-04LX")
    v = o.ask(b"V")
    assert v.startswith(b"V\n0\nVEND:Hokuyo Automatic Co.,Ltd.\n") and v.endswith(b"\n\n")
    assert b"FIRM:3.1.04(02/Aug./2007)\n" in v and b";" not in v


def test_utm_starts_in_scip2(offline):
    o = offline("UTM-30LX")
    assert o.ask(b"SCIP2.0") == b"SCIP2.0\n0Ee\n\n"


def test_ii_time_and_tm1_share_the_clock(offline):
    o = offline("UTM-30LX")
    o.run(until=12.3456)  # the timer starts at power-on
    ii = o.ask(b"II").decode()
    t_ii = int(ii.split("TIME:")[1][:6], 16)
    assert t_ii == 12345
    o.ask(b"TM0")
    from emulators.scip.codec import parse_reply

    assert parse_reply(o.ask(b"TM1")).timestamp == 12345
