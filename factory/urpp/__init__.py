"""The Ultra-Reliable Parallel Processor (URPP): a message-passing multicomputer for
real-time robot control, fault tolerant in its network (an extra-stage delta network,
:mod:`.topology`), its nodes and its software (n-version programs and voters,
:mod:`.voting`); :mod:`.nodes` are its processors, :mod:`.programs` the n-version task
pipeline it runs (:class:`UrppComputer`), :mod:`.diagnosis` the distributed diagnosis and
reconfiguration; :mod:`.switching` simulates its switches and links (virtual cut-through,
store-and-forward, wormhole; :mod:`.elements`, :mod:`.records`), :mod:`.traffic` runs load
experiments, :mod:`.faults` registers its switch and link faults, and :mod:`.reliability`
holds the analytic references."""

from .config import ROBOT_PIPELINE, TaskSpec, UrppConfig, coincident_failure_probability
from .diagnosis import Detection, Diagnosis, DiagnosisConfig, Reconfiguration
from .elements import LinkElement, SwitchElement
from .faults import URPP_TARGET_CLASS, UrppLinkFault, UrppSwitchFault, register_urpp_fault_kinds
from .nodes import (
    NodeConfig,
    ProcessorNode,
    SoftwareVersion,
    UrppDesignFault,
    UrppDesignFaultParams,
    UrppNodeFault,
    UrppNodeFaultParams,
)
from .programs import OUTCOMES, CycleOutcome, Plan, UrppComputer, VoteRecord
from .records import MessageRecord, NetworkStats
from .reliability import absorption_times, nmr_mttf, nmr_reliability, rule_of_three, tmr_reliability
from .replicas import ReplicaGroup, group_unavailability
from .switching import SWITCHING_MODES, SwitchingConfig, SwitchNetwork, zero_load_latency_s
from .topology import (
    Link,
    Node,
    Route,
    build_esdn,
    disjoint_paths,
    internal_links,
    internal_switches,
    link_name,
    node_name,
    processors_of_switch,
    route_by_tag,
    switches,
)
from .traffic import LoadRow, offered_load_sweep, run_uniform_traffic
from .voting import VOTERS, Voter, VoteResult, make_result, register_voter, vote, voter_names

__all__ = [
    "OUTCOMES",
    "ROBOT_PIPELINE",
    "SWITCHING_MODES",
    "URPP_TARGET_CLASS",
    "VOTERS",
    "CycleOutcome",
    "Detection",
    "Diagnosis",
    "DiagnosisConfig",
    "Link",
    "LinkElement",
    "LoadRow",
    "MessageRecord",
    "NetworkStats",
    "Node",
    "NodeConfig",
    "Plan",
    "ProcessorNode",
    "Reconfiguration",
    "ReplicaGroup",
    "Route",
    "SoftwareVersion",
    "SwitchElement",
    "SwitchNetwork",
    "SwitchingConfig",
    "TaskSpec",
    "UrppComputer",
    "UrppConfig",
    "UrppDesignFault",
    "UrppDesignFaultParams",
    "UrppLinkFault",
    "UrppNodeFault",
    "UrppNodeFaultParams",
    "UrppSwitchFault",
    "VoteRecord",
    "VoteResult",
    "Voter",
    "absorption_times",
    "build_esdn",
    "coincident_failure_probability",
    "disjoint_paths",
    "group_unavailability",
    "internal_links",
    "internal_switches",
    "link_name",
    "make_result",
    "nmr_mttf",
    "nmr_reliability",
    "node_name",
    "offered_load_sweep",
    "processors_of_switch",
    "register_urpp_fault_kinds",
    "register_voter",
    "route_by_tag",
    "rule_of_three",
    "run_uniform_traffic",
    "switches",
    "tmr_reliability",
    "vote",
    "voter_names",
    "zero_load_latency_s",
]
