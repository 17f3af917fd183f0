"""Declaration of the nonlinear-encoding layer (read by :mod:`spacecraft_nodes.layers`).

Twin Chua circuits, encoder/decoder, the Lemma-1 stealthy attacker and the residual detector on
the continuous-time observer loop; contract in ``msg_schemas/encoding.yaml``.
"""
from __future__ import annotations

from spacecraft_nodes.encoding import scenario as sc
from spacecraft_nodes.layers import CommandKind, Layer, Sweep

__all__ = ['LAYER']


# The analysis and command-line functions are imported when called: every node process reads this
# declaration (for its hooks), and none of them needs those modules.
def _encoding_section(run):
    from spacecraft_nodes.encoding.analysis import encoding_section

    return encoding_section(run)


def _alarms_section(run):
    from spacecraft_nodes.encoding.analysis import alarms_section

    return alarms_section(run)


def _encoding_text(doc):
    from spacecraft_nodes.encoding.analysis import encoding_text

    return encoding_text(doc)


def _encoding_figures(run, doc, out_dir):
    from spacecraft_nodes.encoding.analysis import encoding_figures

    return encoding_figures(run, doc, out_dir)


def _epsilon_sweep(args):
    from spacecraft_nodes.encoding.cli import epsilon

    return epsilon(args)


def _attack_magnitude_sweep(args):
    from spacecraft_nodes.encoding.cli import attack_magnitude

    return attack_magnitude(args)


def _register_cli(subparsers):
    from spacecraft_nodes.encoding.compare import register

    return register(subparsers)


def _plant_hook(host):
    from spacecraft_nodes.encoding.hooks import PlantEncoding

    return PlantEncoding(host)


def _network_hook(host):
    from spacecraft_nodes.encoding.hooks import NetworkEncoding

    return NetworkEncoding(host)


def _controller_hook(host):
    from spacecraft_nodes.encoding.hooks import ControllerEncoding

    return ControllerEncoding(host)


LAYER = Layer(
    name='encoding',
    sections={
        'observer': (sc.ContinuousObserverSpec, sc.ContinuousObserverSpec()),
        'chua': (sc.ChuaSpec, sc.ChuaSpec()),
        'encoding': (sc.EncodingSpec, sc.EncodingSpec()),
        'stealthy_attack': (sc.StealthyAttackSpec, sc.StealthyAttackSpec()),
        'encoding_detector': (sc.EncodingDetectorSpec, sc.EncodingDetectorSpec()),
    },
    check=sc.check_encoding_layer,
    role_parameters={
        'plant': sc.plant_parameters,
        'network': sc.network_parameters,
        'controller': sc.controller_parameters,
        'encoding_detector': sc.encoding_detector_parameters,
    },
    hooks={'plant': _plant_hook, 'network': _network_hook, 'controller': _controller_hook},
    command_kinds={'stealthy_attack': CommandKind(
        'network', sc.StealthyAttackCommand,
        'Lemma-1 stealthy attack in the network: r_a_n_m, target_axis roll|pitch|yaw, optional '
        'start_s, end_s; start acts from the tick relayed (copy at x_a = 0), change keeps the '
        'copy, stop ends it (the scenario\'s attack is named scenario)')},
    analysis=(('encoding', _encoding_section), ('alarms', _alarms_section)),
    text=_encoding_text,
    figures=_encoding_figures,
    sweeps={
        'epsilon': Sweep(_epsilon_sweep, 'encoding depth eps: peak residual and detection delay of '
                         'the Lemma-1 attack'),
        'attack-magnitude': Sweep(_attack_magnitude_sweep, 'Lemma-1 attack magnitude r_a: peak '
                                  'attitude deviation, linear fit and R^2'),
    },
    register_cli=_register_cli,
)
