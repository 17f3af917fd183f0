"""Declaration of the fault-diagnosis layer (read by :mod:`spacecraft_nodes.layers`).

Sensor faults injected by the plant, the unknown-input observer and the residual detector;
contract in ``msg_schemas/fault_diagnosis.yaml``.
"""
from __future__ import annotations

from spacecraft_nodes.fault_diagnosis import scenario as sc
from spacecraft_nodes.layers import CommandKind, Layer, Sweep

__all__ = ['LAYER']


# The analysis and command-line functions are imported when called: every node process reads this
# declaration (for its hooks), and none of them needs those modules.
def _fault_diagnosis_section(run):
    from spacecraft_nodes.fault_diagnosis.analysis import fault_diagnosis_section

    return fault_diagnosis_section(run)


def _fault_diagnosis_text(doc):
    from spacecraft_nodes.fault_diagnosis.analysis import fault_diagnosis_text

    return fault_diagnosis_text(doc)


def _fault_diagnosis_figures(run, doc, out_dir):
    from spacecraft_nodes.fault_diagnosis.analysis import fault_diagnosis_figures

    return fault_diagnosis_figures(run, doc, out_dir)


def _inertia_sweep(args):
    from spacecraft_nodes.fault_diagnosis.cli import inertia

    return inertia(args)


def _plant_hook(host):
    from spacecraft_nodes.fault_diagnosis.hooks import PlantFaults

    return PlantFaults(host)


LAYER = Layer(
    name='fault_diagnosis',
    sections={
        'faults': (list[sc.ScheduledFault], []),
        'uio': (sc.UioSpec, sc.UioSpec()),
        'detector': (sc.DetectorSpec, sc.DetectorSpec()),
    },
    check=sc.check_fault_layer,
    role_parameters={'plant': sc.plant_parameters, 'uio': sc.uio_parameters,
                     'detector': sc.detector_parameters},
    hooks={'plant': _plant_hook},
    command_kinds={'fault': CommandKind(
        'plant', sc.FaultSpec,
        'sensor fault on the plant: type bias|drift|stuck|noise|intermittent, sensor (1-based '
        'number or name), magnitude in the channel unit (bias_deg_s, bias_deg, ...); '
        'start/change act from the tick relayed, stop ends it')},
    analysis=(('fault_diagnosis', _fault_diagnosis_section),),
    text=_fault_diagnosis_text,
    figures=_fault_diagnosis_figures,
    sweeps={'inertia': Sweep(_inertia_sweep, 'true inertia (1+delta) I_nom, delta -60..+60 %: '
                             'stability, settling, worst fault-free UIO residual vs mu')},
)
