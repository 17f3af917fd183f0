"""The figure fixes and the one plotting style (spacecraft_nodes.plot_style, the layers' plots)."""
import matplotlib.colors as mcolors
import numpy as np
import pytest

from spacecraft_nodes import plot_style
from tests.figures import lines, texts


@pytest.fixture
def captured(monkeypatch):
    """Figures passed to save_figure by a module under test (written as usual)."""
    figures = []
    real = plot_style.save_figure

    def keep(fig, path):
        figures.append(fig)
        return real(fig, path)

    def patch(module):
        monkeypatch.setattr(module, 'save_figure', keep)
        return figures
    return patch


def test_exact_zeros_go_on_one_floor_below_every_positive_value():
    (a, b, mu), floor = plot_style.log_values_with_zero_floor([0.0, 1e-3, 0.0], [2e-16, 0.0],
                                                              [1e-10])
    assert floor == pytest.approx(1e-17)
    assert a.tolist() == [1e-17, 1e-3, 1e-17] and b.tolist() == [2e-16, 1e-17]
    assert plot_style.log_values_with_zero_floor([0.0])[1] == 1e-300


def test_diverging_colours_black_at_zero_and_no_pale_member():
    colours = plot_style.diverging_colours(np.linspace(-0.6, 0.6, 13))
    assert mcolors.to_hex(colours[6]) == '#000000'
    lightness = [np.mean(mcolors.to_rgb(c)) for c in colours]
    assert max(lightness) < 0.75
    reds = [mcolors.to_rgb(c) for c in colours[7:]]
    blues = [mcolors.to_rgb(c) for c in colours[:6]]
    assert all(r > b for r, _, b in reds) and all(b > r for r, _, b in blues)


def test_encoding_comparison_draws_pre_attack_zeros_below_mu_with_a_label(tmp_path):
    from spacecraft_nodes.encoding.plots import plot_encoding_comparison

    t = np.linspace(0.0, 10.0, 101)
    on = np.where(t >= 5.0, 1e-3, 0.0)           # exactly zero before the attack
    off = np.where(t >= 5.0, 1e-16, 0.0)
    zeros = np.zeros_like(t)
    fig = plot_encoding_comparison(t, off, on, 1e-10, zeros, zeros, zeros, zeros, t_attack_s=5.0,
                                   path=tmp_path / 'c.png')
    drawn = lines(fig.axes[0])
    _, y_on = drawn['encoding on']
    assert np.all(y_on[t < 5.0] < 1e-10) and np.all(y_on[t < 5.0] < off[t >= 5.0].min())
    assert any(a.get_text() == 'exactly 0' for a in fig.axes[0].texts)
    assert (tmp_path / 'c.png').stat().st_size > 0


def test_fault_reconstruction_has_a_title_and_draws_the_truth_on_top(tmp_path, captured):
    from spacecraft_nodes.fault_diagnosis import plots

    figures = captured(plots)
    t = np.arange(100) * 0.1
    x = np.sin(t) * 1e-3
    plots.plot_fault_reconstruction(t, x + 1e-3, x, np.full(100, 1e-3), np.full(100, 1e-3),
                                    tmp_path / 'f.png', truth=x)
    (fig,) = figures
    assert 'pitch rate' in texts(fig)['suptitle']
    top = {line.get_label(): line for line in fig.axes[0].get_lines()}
    assert top['true'].get_zorder() > top['UIO estimate'].get_zorder()
    assert top['true'].get_linestyle() == '--'


def test_the_inertia_sweep_draws_the_design_inertia_black(tmp_path, captured):
    from spacecraft_nodes.fault_diagnosis import plots
    from spacecraft_nodes.fault_diagnosis.core.robustness import InertiaSweepConfig, inertia_sweep

    figures = captured(plots)
    result = inertia_sweep(InertiaSweepConfig(deltas=(-0.3, 0.0, 0.3), duration_s=40.0,
                                              step_time_s=5.0))
    plots.plot_inertia_sweep(result, tmp_path / 'i.png')
    left = {line.get_label(): line for line in figures[0].axes[0].get_lines()}
    assert mcolors.to_hex(left['+0 %'].get_color()) == '#000000'


def test_the_decoded_subset_is_drawn_as_dots_with_the_share_per_sensor(tmp_path, captured):
    from spacecraft_nodes.secure_estimation import plots

    figures = captured(plots)
    t = np.arange(200) * 0.1
    excluded = np.where(np.arange(200) % 2 == 0, 1, 2)     # switches every sample
    excluded[:100] = 3
    pi = np.ones((200, 3))
    plots.plot_decoder_case(t, pi, ['excl. 1', 'excl. 2', 'excl. 3'], excluded, [4],
                            np.zeros(200), np.zeros(200), np.zeros(200), tmp_path / 's.png',
                            n_sensors=6, attack_start_s=10.0)
    ax = figures[0].axes[1]
    dots = [line for line in ax.get_lines() if line.get_label().startswith('left out')]
    assert dots and all(line.get_linestyle() == 'None' for line in dots)
    assert sorted(a.get_text() for a in ax.texts) == ['50 %', '50 %']


def test_the_loss_sweep_labels_every_y_axis(tmp_path, monkeypatch):
    from spacecraft_nodes.run import link_sweep

    figures = []
    real = plot_style.save_figure
    monkeypatch.setattr(plot_style, 'save_figure', lambda fig, p: figures.append(fig) or real(fig, p))
    rows = [{'scenario': name, 'loss': loss, 'bursty': False, 'decoded_correct_fraction': 1.0,
             'angle_error_rms_deg': 0.01, 'detection_delay_s': 0.1}
            for name in ('sse_rate_gyro_attack', 'uio_pitch_gyro_bias') for loss in (0.0, 0.1)]
    link_sweep._figure(rows, tmp_path / 'loss.png')
    assert all(texts(figures[0])['ylabels'])
