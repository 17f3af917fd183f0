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
