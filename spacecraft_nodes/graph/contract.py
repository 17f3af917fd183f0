"""The topic contract (``msg_schemas/topics.yaml``) as Python objects.

Every node, the recorder, the orchestrator and the tests read the contract through
:func:`load_contract`; nothing else hard-codes a topic name, a type or a QoS.

Names and namespaces: the contract spells each topic once, as it is named in the default namespace
``/`` (``/plant/measurement``).  A node creates its endpoints with the *relative* name
(:attr:`TopicSpec.ros_name`, ``plant/measurement``), so rclpy expands it against the node's
namespace exactly as for any ROS node (``--ros-args -r __ns:=/sc1`` gives
``/sc1/plant/measurement``); the topics marked ``absolute`` (``/rosout``, ``/parameter_events``,
``/diagnostics``: global by ROS convention) keep their name in every namespace.
:func:`resolve_name` is that expansion (the recorder's bag names, the tools that reach a namespaced
graph), :func:`contract_name` its inverse (reading a namespaced bag).  ``/clock`` is relative: with
``use_sim_time`` off (nodes read the time from ``/clock`` and the stamps, not from their ROS clock)
each spacecraft's driver ticks its own ``<namespace>/clock``, so two spacecraft in one ROS domain are
two independent lockstep graphs whose barriers never wait for each other.
"""
from __future__ import annotations

import dataclasses
import functools
import importlib
import re
from dataclasses import dataclass, field
from pathlib import Path

from spacecraft_nodes.errors import ContractError
from spacecraft_nodes.graph.frame_packing import FRAMED_FLAG, frames_name
from spacecraft_nodes.yamlio import load_yaml

__all__ = ['ContractError', 'QosSpec', 'TopicSpec', 'RoleSpec', 'Contract', 'load_contract', 'schema_dir',
           'DEFAULT_NAMESPACE', 'validate_namespace', 'resolve_name', 'contract_name']

#: the namespace of a run started without --namespace: the contract's names unchanged
DEFAULT_NAMESPACE = '/'


def schema_dir() -> Path:
    """Directory holding the contract YAML files (inside the package, or the source tree)."""
    package = Path(__file__).resolve().parents[1]
    for candidate in (package / 'msg_schemas', package.parent / 'msg_schemas'):
        if (candidate / 'topics.yaml').is_file():
            return candidate
    raise ContractError(f'msg_schemas/topics.yaml not found next to {package}')


@dataclass(frozen=True)
class QosSpec:
    reliability: str
    durability: str
    history: str
    depth: int

    def profile(self):
        """The rclpy ``QoSProfile`` (imported lazily: the contract is readable without ROS)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        return QoSProfile(
            reliability=ReliabilityPolicy[self.reliability.upper()],
            durability=DurabilityPolicy[self.durability.upper()],
            history=HistoryPolicy[self.history.upper()],
            depth=self.depth,
        )

    def rosbags_qos(self):
        """The same profile as a ``rosbags`` Qos, for the bag's offered_qos_profiles."""
        from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                        QosReliability, QosTime)

        infinite = QosTime(0x7FFFFFFF, 0xFFFFFFFF)
        return Qos(
            history=QosHistory[self.history.upper()],
            depth=self.depth,
            reliability=QosReliability[self.reliability.upper()],
            durability=QosDurability[self.durability.upper()],
            deadline=infinite, lifespan=infinite,
            liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=infinite,
            avoid_ros_namespace_conventions=False,
        )


@dataclass(frozen=True)
class TopicSpec:
    name: str
    type: str
    publishers: tuple[str, ...]
    subscribers: tuple[str, ...]
    qos: QosSpec
    record: bool
    lockstep: bool
    infrastructure: bool = False
    fields: dict = field(default_factory=dict, compare=False, hash=False)
    enabled_by: str | None = None  # scenario path; the topic exists only when it is true
    absolute: bool = False  # global name (ROS infrastructure): never prefixed by a namespace
    packs: bool = True  # may be packed in a framed run (contract key ``pack``; see Contract.packable)
    packed: bool = False  # framed run: travels as frames on ``<name>/frames`` (graph/frame_packing.py)

    @property
    def ros_name(self) -> str:
        """The name a node creates the endpoint with: relative (``plant/measurement``), which
        rclpy expands against the node's namespace, or the absolute name of a global topic."""
        return self.name if self.absolute else self.name.lstrip('/')

    @property
    def wire_name(self) -> str:
        """The name its endpoints are created with: :attr:`ros_name`, or in a framed run the
        name its frames travel on (:func:`~spacecraft_nodes.graph.frame_packing.frames_name`)."""
        return frames_name(self.ros_name) if self.packed else self.ros_name

    @property
    def barrier_subscribers(self) -> tuple[str, ...]:
        """Roles whose receive counts the lockstep barrier waits for (recorder included)."""
        subs = tuple(self.subscribers)
        if self.record and 'recorder' not in subs:
            subs += ('recorder',)
        return subs

    def msg_class(self):
        """Import and return the Python message class, e.g. ``sensor_msgs.msg.JointState``."""
        package, kind, name = self.type.split('/')
        return getattr(importlib.import_module(f'{package}.{kind}'), name)

    def wire_class(self):
        """The class of what travels: :meth:`msg_class`, or ``UInt8MultiArray`` frames when packed."""
        if not self.packed:
            return self.msg_class()
        from std_msgs.msg import UInt8MultiArray

        return UInt8MultiArray


@dataclass(frozen=True)
class RoleSpec:
    """A node role: what it does, which module runs it and when the orchestrator starts it.

    ``enabled_by`` is a dotted scenario path (e.g. ``uio.enabled``); the role runs when that field
    is true.  Roles without it always run (graph roles) or live in the orchestrator
    (``sim_driver``, ``recorder``, which have no ``module``).
    """

    name: str
    description: str
    module: str | None = None
    node_class: str | None = None
    enabled_by: str | None = None

    def load_class(self):
        return getattr(importlib.import_module(self.module), self.node_class)


@dataclass(frozen=True)
class Contract:
    schema_version: int
    roles: dict   # name -> RoleSpec
    topics: dict  # name -> TopicSpec
    hooks: dict = field(default_factory=dict)  # layer (schema file stem) -> {host role: what the hook does}
    # scenario flag (dotted path) -> {topic: {'publishers': (...), 'subscribers': (...)}}: a layer
    # that reroutes existing topics when its flag is on (see resolved())
    overrides: dict = field(default_factory=dict, compare=False, hash=False)

    def resolved(self, flags) -> 'Contract':
        """The contract of a run in which the scenario flags ``flags`` are true: each layer's
        ``overrides`` for those flags replace the publishers or subscribers of the topics they name
        (e.g. with ``link.security.enabled`` the controller, not the network, publishes the
        measurement it opened from a sealed frame).  With :data:`FRAMED_FLAG` (a framed link)
        every :meth:`packable` topic is marked ``packed``."""
        flags = set(flags)
        framed = FRAMED_FLAG in flags
        flags = [f for f in self.overrides if f in flags]
        if not flags and not framed:
            return self
        topics = dict(self.topics)
        for flag in flags:
            for name, change in self.overrides[flag].items():
                topics[name] = dataclasses.replace(topics[name], **change)
        if framed:
            topics = {name: dataclasses.replace(t, packed=True) if self.packable(t) else t
                      for name, t in topics.items()}
        return Contract(self.schema_version, self.roles, topics, self.hooks, self.overrides)

    def packable(self, topic: TopicSpec) -> bool:
        """Is ``topic`` packed in a framed run: a lockstep data topic published only by the
        graph's nodes (not ``/clock``, the driver's events and commands), unless the contract says
        ``pack: false`` (``/diagnostics``, which generic tools read and no node publishes per
        sample)?  See :mod:`spacecraft_nodes.graph.frame_packing`."""
        return (topic.packs and topic.lockstep and not topic.infrastructure and not topic.absolute
                and bool(topic.publishers)
                and all(self.roles[r].module is not None for r in topic.publishers))

    def flags(self) -> list[str]:
        """The scenario flags the contract depends on: those of the layers' ``overrides``, and
        :data:`FRAMED_FLAG`."""
        return [*self.overrides, FRAMED_FLAG]

    def topic(self, name: str) -> TopicSpec:
        try:
            return self.topics[name]
        except KeyError:
            raise ContractError(f'topic {name!r} is not in the contract (msg_schemas/topics.yaml)') from None

    def published_by(self, role: str, *, include_infrastructure: bool = False) -> list[TopicSpec]:
        return [t for t in self.topics.values() if role in t.publishers
                and (include_infrastructure or not t.infrastructure)]

    def subscribed_by(self, role: str) -> list[TopicSpec]:
        return [t for t in self.topics.values() if role in t.barrier_subscribers]

    def recorded(self) -> list[TopicSpec]:
        return [t for t in self.topics.values() if t.record]

    def lockstep_topics(self) -> list[TopicSpec]:
        return [t for t in self.topics.values() if t.lockstep]

    def active_topics(self, enabled=None) -> list[TopicSpec]:
        """Topics that exist in a run: those without ``enabled_by``, or whose field is true."""
        return [t for t in self.topics.values()
                if t.enabled_by is None or (enabled is not None and enabled(t.enabled_by))]

    def graph_roles(self, enabled=None) -> list[str]:
        """Roles run as node processes (not the orchestrator's driver and recorder).

        ``enabled(path) -> bool`` decides the roles that have ``enabled_by``; without it only the
        always-on roles are returned.
        """
        out = []
        for name, role in self.roles.items():
            if role.module is None:
                continue
            if role.enabled_by is None or (enabled is not None and enabled(role.enabled_by)):
                out.append(name)
        return out


def _parse(raw: dict, source: str, extra: list[tuple[str, dict]] = ()) -> Contract:
    try:
        profiles = {k: QosSpec(**v) for k, v in raw['qos_profiles'].items()}
        roles = {}
        hooks = {}
        topic_items = list(raw['topics'].items())
        for src, doc in [(source, raw), *extra]:
            for name, spec in (doc.get('roles') or {}).items():
                if name in roles:
                    raise ContractError(f'{src}: role {name!r} is defined twice')
                if isinstance(spec, str):
                    spec = {'description': spec}
                roles[name] = RoleSpec(name, spec.get('description', ''), spec.get('module'),
                                       spec.get('class'), spec.get('enabled_by'))
            if doc is not raw:
                topic_items += list((doc.get('topics') or {}).items())
                hooks[Path(src).stem] = dict(doc.get('hooks') or {})
        topics = {}
        for name, spec in topic_items:
            if name in topics:
                raise ContractError(f'{source}: topic {name} is defined twice')
            qos = spec['qos']
            qos = profiles[qos] if isinstance(qos, str) else QosSpec(**qos)
            topic = TopicSpec(
                name=name, type=spec['type'],
                publishers=tuple(spec.get('publishers', ())),
                subscribers=tuple(spec.get('subscribers', ())),
                qos=qos, record=bool(spec.get('record', True)),
                lockstep=bool(spec.get('lockstep', True)),
                infrastructure=bool(spec.get('infrastructure', False)),
                fields=dict(spec.get('fields', {})),
                enabled_by=spec.get('enabled_by'),
                absolute=bool(spec.get('absolute', False)),
                packs=bool(spec.get('pack', True)),
            )
            for role in topic.publishers + topic.subscribers:
                if role not in roles:
                    raise ContractError(f'{source}: topic {name}: unknown role {role!r}')
            topics[name] = topic
        overrides = {}
        for src, doc in extra:
            for flag, changes in (doc.get('overrides') or {}).items():
                for name, change in changes.items():
                    if name not in topics:
                        raise ContractError(f'{src}: overrides.{flag}: unknown topic {name}')
                    if not set(change) <= {'publishers', 'subscribers'}:
                        raise ContractError(f'{src}: overrides.{flag}.{name}: only publishers and '
                                            f'subscribers can be overridden')
                    change = {k: tuple(v) for k, v in change.items()}
                    for role in sum(change.values(), ()):
                        if role not in roles:
                            raise ContractError(f'{src}: overrides.{flag}.{name}: unknown role {role!r}')
                    overrides.setdefault(flag, {})[name] = change
        for layer, hooked in hooks.items():
            for role in hooked:
                if role not in roles:
                    raise ContractError(f'{layer}: hooks: unknown role {role!r}')
        return Contract(int(raw['schema_version']), roles, topics, hooks, overrides)
    except (KeyError, TypeError) as exc:
        raise ContractError(f'{source}: malformed contract ({exc})') from None


_NS_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


def validate_namespace(namespace: str) -> str:
    """The fully qualified form of ``namespace`` (``sc1`` -> ``/sc1``; ``/`` stays), checked with the
    rules of a ROS 2 namespace (rcl's ``rmw_validate_namespace``): ``/``-separated tokens of
    letters, digits and underscores, none starting with a digit, no empty token, no trailing ``/``.
    Raises :class:`ContractError` with one line."""
    text = str(namespace)
    if not text:
        raise ContractError("namespace '' is not a valid ROS namespace: empty (the default is '/')")
    full = text if text.startswith('/') else '/' + text
    if full == DEFAULT_NAMESPACE:
        return full
    tokens = full[1:].split('/')
    bad = next((t for t in tokens if not _NS_TOKEN.fullmatch(t)), None)
    if bad is not None or len(full) > 200:
        why = ('an empty token' if bad == '' else f'token {bad!r} is not letters, digits and '
               f'underscores starting with a letter or underscore') if bad is not None else 'too long'
        raise ContractError(f'namespace {text!r} is not a valid ROS namespace: {why}')
    return full


def resolve_name(name: str, namespace: str = DEFAULT_NAMESPACE, contract: 'Contract | None' = None) -> str:
    """The fully qualified name of contract topic ``name`` for a node in ``namespace`` (rclpy's
    expansion of the relative :attr:`TopicSpec.ros_name`: namespace + ``/`` + name)."""
    namespace = validate_namespace(namespace)
    spec = (contract or load_contract()).topics.get(name)
    if namespace == DEFAULT_NAMESPACE or (spec is not None and spec.absolute):
        return name
    return namespace + '/' + name.lstrip('/')


def contract_name(fq_name: str, namespace: str = DEFAULT_NAMESPACE, contract: 'Contract | None' = None) -> str | None:
    """The contract topic whose name in ``namespace`` is ``fq_name`` (the inverse of
    :func:`resolve_name`), or None when ``fq_name`` is not one of that namespace's topics."""
    contract = contract or load_contract()
    namespace = validate_namespace(namespace)
    if fq_name in contract.topics and (namespace == DEFAULT_NAMESPACE or contract.topics[fq_name].absolute):
        return fq_name
    prefix = namespace + '/'
    if namespace != DEFAULT_NAMESPACE and fq_name.startswith(prefix):
        name = '/' + fq_name[len(prefix):]
        if name in contract.topics and not contract.topics[name].absolute:
            return name
    return None


@functools.lru_cache(maxsize=None)
def load_contract(path: str | None = None) -> Contract:
    """Load (once) and return the topic contract.

    ``topics.yaml`` holds the QoS profiles, the core roles and topics; every other
    ``msg_schemas/*.yaml`` adds the roles and topics of one layer (same format, no profiles).
    """
    file = Path(path) if path else schema_dir() / 'topics.yaml'
    with open(file, encoding='utf-8') as fh:
        raw = load_yaml(fh)
    extra = []
    for layer in sorted(file.parent.glob('*.yaml')):
        if layer.name != file.name:
            with open(layer, encoding='utf-8') as fh:
                extra.append((str(layer), load_yaml(fh) or {}))
    return _parse(raw, str(file), extra)
