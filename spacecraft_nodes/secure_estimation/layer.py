"""Declaration of the secure-state-estimation layer (read by :mod:`spacecraft_nodes.layers`).

Sensor attacks injected by the network and the secure state estimator; contract in
``msg_schemas/secure_estimation.yaml``.
"""
from __future__ import annotations

from spacecraft_nodes.layers import CommandKind, Layer, Sweep
from spacecraft_nodes.secure_estimation import scenario as sc

__all__ = ['LAYER']


# The analysis and command-line functions are imported when called: every node process reads this
# declaration (for its hooks), and none of them needs those modules.
def _secure_estimation_metrics(run):
    from spacecraft_nodes.secure_estimation.analysis import secure_estimation_metrics

    return secure_estimation_metrics(run)


def _secure_estimation_text(doc):
    from spacecraft_nodes.secure_estimation.analysis import secure_estimation_text

    return secure_estimation_text(doc)


def _secure_estimation_figures(run, doc, out_dir):
    from spacecraft_nodes.secure_estimation.analysis import secure_estimation_figures

    return secure_estimation_figures(run, doc, out_dir)


def _sse_bias_sweep(args):
    from spacecraft_nodes.secure_estimation.cli import cmd_sweep_sse_bias

    return cmd_sweep_sse_bias(args)


def _register_cli(subparsers):
    from spacecraft_nodes.secure_estimation.cli import register

    return register(subparsers)


def _network_hook(host):
    from spacecraft_nodes.secure_estimation.hooks import NetworkSensorAttacks

    return NetworkSensorAttacks(host)


LAYER = Layer(
    name='secure_estimation',
    sections={
        'secure_estimator': (sc.SecureEstimatorSpec, sc.SecureEstimatorSpec()),
        'sensor_attacks': (list[sc.ScheduledSensorAttack], []),
    },
    check=sc.check_scenario,
    role_parameters={'network': sc.network_attack_parameters,
                     'secure_estimator': sc.secure_estimator_parameters},
    hooks={'network': _network_hook},
    command_kinds={'sensor_attack': CommandKind(
        'network', sc.SensorAttackSpec,
        'additive sensor attack on the uplink: type bias|ramp|sinusoid, sensor (1-based number '
        'or name), bias_deg|bias_deg_s, slope_deg_per_s|slope_deg_s_per_s, amplitude_deg|'
        'amplitude_deg_s + frequency_hz; start/change act from the tick relayed, stop ends it')},
    analysis=(('secure_estimation', _secure_estimation_metrics),),
    text=_secure_estimation_text,
    figures=_secure_estimation_figures,
    sweeps={'sse-bias': Sweep(_sse_bias_sweep, 'deterministic sensor-bias sweep of the '
                              'secure state estimator (six, nine, compact)')},
    register_cli=_register_cli,
)
