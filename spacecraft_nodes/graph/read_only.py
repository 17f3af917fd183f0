"""Parameters that are read only while a node runs: a ``SetParameters`` call gets a refusal with
the reason, not a silent success that changes nothing.

Every graph node reads its parameters once, when it is built (the model, the gains, the
detector's thresholds are made from them); a later ``ros2 param set`` would change the parameter
but not the node, so it is refused.  The one exception is the network node's live link and
sensor-attack parameters (:mod:`spacecraft_nodes.graph.live_parameters`), which it handles itself.
A scenario value is changed by restarting the run with ``--set <path>=<value>``.

Declarations pass: rclpy runs the set-parameters callbacks for ``declare_parameter`` too, and a
node may declare after registering (the detector declares its sources' parameters); only a
parameter that already exists is refused.
"""
from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult

__all__ = ['refuse_parameter_changes', 'read_only_reason', 'RUN_PARAMETERS']

#: parameters the orchestrator sets for the run, not scenario paths (no ``--set`` for them)
RUN_PARAMETERS = frozenset({'use_sim_time', 'contract_flags', 'graph_roles'})


def read_only_reason(names) -> str:
    """The refusal of a change of the parameters ``names`` (dotted scenario paths, except
    :data:`RUN_PARAMETERS`)."""
    names = list(names)
    scenario = [n for n in names if n not in RUN_PARAMETERS]
    how = (f'restart with --set {scenario[0]}=<value>' if scenario
           else 'set by the orchestrator for the run')
    return f'{", ".join(names)}: read only while running; {how}'


def refuse_parameter_changes(node) -> None:
    """Make every declared parameter of ``node`` read only (module docstring)."""
    def on_set(params) -> SetParametersResult:
        fixed = [p.name for p in params if node.has_parameter(p.name)]
        if fixed:
            return SetParametersResult(successful=False, reason=read_only_reason(fixed))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
