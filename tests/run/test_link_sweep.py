import pytest

from spacecraft_nodes.core.link import LinkParameters
from spacecraft_nodes.scenario import load_scenario
from spacecraft_nodes.run.link_sweep import BURST_MEAN_SAMPLES, link_overrides


@pytest.mark.parametrize('p', [0.1, 0.3, 0.5])
def test_bursty_overrides_have_the_same_mean_loss_and_the_promised_burst_length(p):
    s = load_scenario('sse_rate_gyro_attack', link_overrides(p, bursty=True))
    up = s.link.uplink
    params = LinkParameters(drop_probability=up.drop_probability, p_good_to_bad=up.p_good_to_bad,
                            p_bad_to_good=up.p_bad_to_good, loss_bad=up.loss_bad)
    assert params.mean_loss_rate() == pytest.approx(p)
    assert 1.0 / up.p_bad_to_good == pytest.approx(BURST_MEAN_SAMPLES)
    iid = load_scenario('sse_rate_gyro_attack', link_overrides(p, bursty=False)).link.uplink
    assert iid.drop_probability == pytest.approx(p) and iid.p_good_to_bad == 0.0


def test_the_loss_campaigns_hold_the_sweep_points_and_point_of_inverts_link_overrides():
    from spacecraft_nodes.campaign import expand, load_campaign
    from spacecraft_nodes.run.link_sweep import CAMPAIGNS, LOSS_RATES, point_of
    from spacecraft_nodes.scenario import parse_value

    expected = [(p, b) for b in (False, True) for p in LOSS_RATES if not (b and p == 0.0)]
    for scenario, name in CAMPAIGNS.items():
        spec = load_campaign(name)
        assert spec.base == scenario
        points = [point_of(r.overrides) for r in expand(spec)]
        assert points == [(pytest.approx(p), b) for p, b in expected]
        for p, bursty in expected:
            overrides = dict(o.split('=', 1) for o in link_overrides(p, bursty))
            assert point_of({k: parse_value(v) for k, v in overrides.items()}) == (pytest.approx(p), bursty)
