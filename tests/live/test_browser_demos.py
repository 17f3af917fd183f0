"""The demo pages in a real headless Chromium, against the real graph (CDP, no mock).

Each test starts ``spacecraft demo`` (in-process graph, real time), opens the page, clicks its
controls and waits on the page's own state (its simulation time, run index and command answers),
then reads the verdicts off the page.  Screenshots are kept in ``test-artifacts/live/``.
Skipped, saying so, where no Chromium is installed (``scripts/test.sh`` installs Debian's).
"""
from __future__ import annotations

import threading
from pathlib import Path

import pytest

from tests.live.cdp import Browser, chromium_path

pytest.importorskip('websockets')
ARTIFACTS = Path(__file__).resolve().parents[2] / 'test-artifacts' / 'live'
CHROMIUM = chromium_path()
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason='no Chromium on this machine: install Debian\'s '
                                '`chromium` package (scripts/test.sh does, as root) to run the browser tests')


@pytest.fixture
def demo(tmp_path):
    """Start a demo of the given kind; yield its page URL; end it."""
    from spacecraft_nodes.live.demo import run_demo

    started = []

    def start(kind):
        ready, quit_event, out = threading.Event(), threading.Event(), {}
        thread = threading.Thread(target=lambda: out.setdefault('code', run_demo(
            kind, port=0, in_process=True, bag_root=tmp_path / 'bags', log=lambda m: None,
            on_ready=lambda url: (out.setdefault('url', url), ready.set()), quit_event=quit_event)),
            daemon=True)
        thread.start()
        assert ready.wait(60), 'the demo page was not served'
        started.append((thread, quit_event, out))
        return out['url']

    yield start
    for thread, quit_event, out in started:
        quit_event.set()
        thread.join(60)
        assert out.get('code') == 0


@pytest.fixture
def browser():
    b = Browser(CHROMIUM)
    yield b
    b.close()


def _sim_time(browser) -> float:
    return float(browser.js("document.getElementById('sim-time').dataset.tS"))


def _applied_t(browser, run_index: int) -> float:
    """Simulation time at which the network reported the page's attack applied in this run."""
    return browser.wait_for(
        f"(document.getElementById('sim-time').dataset.run == '{run_index}') && "
        "Demo.state.statuses.filter(s => s.status === 'applied' && s.kind === 'sensor_attack' && "
        "s.action === 'start').map(s => ({t: s.seen_t_s})).pop()",
        f'the attack applied in graph {run_index}')['t']


def _pi(browser) -> dict:
    return browser.js("Object.fromEntries([...document.querySelectorAll('#pi-table tbody tr')]"
                      ".map(r => [r.dataset.subset, Number(r.dataset.value)]))")


def _channel(browser) -> dict:
    return browser.js("Object.fromEntries(Object.entries(document.getElementById('channel-latest').dataset)"
                      ".map(([k, v]) => [k, Number(v)]))")


def test_sse_demo_angle_attack_fools_six_sensors_and_nine_reject_it(demo, browser):
    browser.goto(demo('sse'))
    browser.wait_for("Number(document.getElementById('sim-time').dataset.tS) > 2", 'the graph running')
    # six sensors: only the three subsets that leave out one gyro are observable
    assert sorted(_pi(browser)) == ['excl_1', 'excl_2', 'excl_3']
    browser.js("document.getElementById('attack-4').click()")
    t_applied = _applied_t(browser, 1)
    browser.wait_for(f"Number(document.getElementById('sim-time').dataset.tS) > {t_applied + 4}",
                     '4 s of the attack')
    verdict = browser.js("document.getElementById('verdict').dataset.verdict")
    text = browser.js("document.getElementById('verdict').textContent")
    pi = _pi(browser)
    ch = _channel(browser)
    browser.screenshot(ARTIFACTS / 'sse_six_sensors_attack_sensor_4.png')
    assert verdict == 'fooled', text
    assert 'sensor 4' in text
    assert 'excl_4' not in pi          # no candidate subset can leave the roll-angle sensor out
    # the secure estimate follows the 5 deg bias: it sits ~5 deg from the true roll angle
    assert ch['estimate'] - ch['true'] == pytest.approx(5.0, abs=1.5)
    assert 'blind spot' in browser.js("document.getElementById('watch').textContent")

    browser.js("document.getElementById('redundant').click()")
    browser.wait_for("document.getElementById('sim-time').dataset.run == '2' && "
                     "document.getElementById('phase').dataset.phase === 'running'", 'the nine-sensor graph running')
    t_applied = _applied_t(browser, 2)
    # the observers settle over the first ~6 s of a run; judge after that and 4 s of the attack
    browser.wait_for(f"Number(document.getElementById('sim-time').dataset.tS) > {max(t_applied + 4, 8)} && "
                     "document.getElementById('verdict').dataset.verdict === 'rejected'",
                     'the attack rejected by the nine-sensor decoder')
    pi = _pi(browser)
    ch = _channel(browser)
    browser.screenshot(ARTIFACTS / 'sse_nine_sensors_attack_sensor_4.png')
    assert sorted(pi, key=lambda k: int(k.split('_')[1])) == [f'excl_{i}' for i in range(1, 10)]
    assert min(pi, key=pi.get) == 'excl_4'
    assert pi['excl_4'] < 0.2 * min(v for k, v in pi.items() if k != 'excl_4')
    assert abs(ch['estimate'] - ch['true']) < 0.5    # locked on the truth, not on the 5 deg bias
    assert browser.js("document.getElementById('redundant').checked") is True


def test_encoding_demo_stealthy_attack_raises_the_alarm_and_stops(demo, browser):
    browser.goto(demo('encoding'))
    # launch after the encoding started (2 s) and the detector armed mu (0.5 s calibration)
    mu = browser.wait_for("Number(document.getElementById('sim-time').dataset.tS) > 2.8 && Demo.state.latest.mu",
                          'the detector armed')
    assert browser.js("document.getElementById('alarm').dataset.alarm") == '0'
    browser.js("document.getElementById('stealthy').click()")
    t_on = browser.wait_for(
        "Demo.state.statuses.filter(s => s.kind === 'stealthy_attack' && s.action === 'start' && "
        "s.status === 'applied').map(s => ({t: s.seen_t_s})).pop()", 'the stealthy attack applied')['t']
    browser.wait_for("document.getElementById('alarm').dataset.alarm === '1'", 'the alarm latched')
    browser.wait_for(f"Number(document.getElementById('sim-time').dataset.tS) > {t_on + 1.0}", '1 s of the attack')
    state = browser.js('Demo.state')
    browser.screenshot(ARTIFACTS / 'encoding_stealthy_attack.png')
    residual = dict(zip(state['series']['residual']['t'], state['series']['residual']['v']))
    before = [v for t, v in residual.items() if 2.6 < t < t_on]
    after = [v for t, v in residual.items() if t > t_on]
    assert before and max(before) <= mu             # the encoded loop is quiet without the attack
    assert max(after) > 1e3 * mu                    # and leaps decades above mu at the injection
    # detection is not prevention: the true pitch leaves the deceived estimate (x_hat = x exactly
    # before the attack: plant and observer integrate the same map)
    true, est = ({t: v for t, v in zip(state['series'][k]['t'], state['series'][k]['v'])}
                 for k in ('theta_true', 'theta_estimate'))
    gap = {t: abs(true[t] - est[t]) for t in true.keys() & est.keys()}
    assert max(g for t, g in gap.items() if t < t_on) < 1e-6
    assert gap[max(gap)] > 0.1
    assert len(state['latest']['portrait']) > 100   # the attractor panel has its samples
    assert 'latched' in browser.js("document.getElementById('watch').textContent")

    browser.js("document.getElementById('stealthy').click()")
    browser.wait_for("Demo.state.statuses.some(s => s.kind === 'stealthy_attack' && s.action === 'stop' && "
                     "s.status === 'applied')", 'the stealthy attack stopped')
    browser.wait_for("Demo.state.latest.attack_active === false", 'the attacker reporting itself inactive')
    browser.wait_for("document.getElementById('watch').textContent.includes('recover')", 'the recovery explained')
    assert browser.js("document.getElementById('alarm').dataset.alarm") == '1'   # latched, like an intrusion alert
    browser.screenshot(ARTIFACTS / 'encoding_stealthy_attack_stopped.png')
