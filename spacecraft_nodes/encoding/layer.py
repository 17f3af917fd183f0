"""Declaration of the nonlinear-encoding layer (read by :mod:`spacecraft_nodes.layers`).

Twin Chua circuits, encoder/decoder, the Lemma-1 stealthy attacker and the residual detector on
the continuous-time observer loop; contract in ``msg_schemas/encoding.yaml``.
"""
from __future__ import annotations

from spacecraft_nodes.encoding import analysis, cli, compare
from spacecraft_nodes.encoding import scenario as sc
from spacecraft_nodes.layers import CommandKind, Layer, Sweep

__all__ = ['LAYER']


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
    analysis=(('encoding', analysis.encoding_section), ('alarms', analysis.alarms_section)),
    text=analysis.encoding_text,
    figures=analysis.encoding_figures,
    sweeps={
        'epsilon': Sweep(cli.epsilon, 'encoding depth eps: peak residual and detection delay of '
                         'the Lemma-1 attack'),
        'attack-magnitude': Sweep(cli.attack_magnitude, 'Lemma-1 attack magnitude r_a: peak '
                                  'attitude deviation, linear fit and R^2'),
    },
    register_cli=compare.register,
)
