"""The navigator command a run starts: an estimate-only run gets the same handling whether the
reference navigator's template was given with --nav or not."""

from harness.fixtures import DEFAULT_NAV, DEFAULT_NAV_LOCALIZE, ORTHONAV, navigator_template
from harness.process import expand


def test_the_default_template_follows_the_scenario():
    assert navigator_template(None, estimate_only=False) == DEFAULT_NAV
    assert navigator_template(None, estimate_only=True) == DEFAULT_NAV_LOCALIZE


def test_a_given_reference_template_localizes_only_in_an_estimate_only_run():
    mutant = DEFAULT_NAV.replace(str(ORTHONAV), "/tmp/build/orthonav")
    assert navigator_template(mutant, estimate_only=True).endswith(" --localize-only")
    assert navigator_template(mutant, estimate_only=False) == mutant
    already = mutant + " --localize-only"
    assert navigator_template(already, estimate_only=True) == already


def test_another_navigator_is_told_by_a_placeholder():
    other = "python -m mynav --only-localize={estimate_only} --scan {lidar_h}"
    assert navigator_template(other, estimate_only=True) == other  # its own flags, untouched
    argv = expand(other, {"estimate_only": "1", "lidar_h": "/dev/pts/3"})
    assert argv == ["python", "-m", "mynav", "--only-localize=1", "--scan", "/dev/pts/3"]
