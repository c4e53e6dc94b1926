"""The cell as an OPC 30050 PackML object: the address space, the state mapping and the command table.

The model is the OPC Foundation's own PackML nodeset (``nodesets/Opc.Ua.PackML.NodeSet2.xml``, MIT, as the
``node-opcua-nodesets`` package ships it), imported as is. The cell is one ``PackMLBaseObjectType`` instance,
``Objects/PanelCell``, with every optional child its types declare (asyncua instantiates the optional children of
the top object only; :func:`complete` adds those of the nested objects). The process's machine keeps its own
PackML names (:data:`services.process.machine.PACKML`); here each is the three nested PackML state machines'
current states: ``BaseStateMachine`` (Aborted or Cleared), inside Cleared ``MachineState`` (Stopped or Running),
inside Running ``ExecuteState`` (Idle, Execute, Held, Suspended, Complete).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from asyncua import Node, Server, ua
from asyncua.common.instantiate_util import instantiate
from asyncua.common.ua_utils import get_node_supertypes

from schemas import ProcessCommandKind as Cmd

NODESET = Path(__file__).resolve().parent / "nodesets" / "Opc.Ua.PackML.NodeSet2.xml"
PACKML_URI = "http://opcfoundation.org/UA/PackML/"
CELL_URI = "urn:panel-cell"  # our own namespace: the vendor methods and variables
BASE_OBJECT_TYPE = 6  # PackMLBaseObjectType, ns=PackML
UNIT_MODE_PRODUCE = 1  # ProductionMaintenanceModeEnum: Produce

# the process's PackML name -> (BaseStateMachine, MachineState, ExecuteState) current states ("" where not active)
STATES: dict[str, tuple[str, str, str]] = {
    "Aborted": ("Aborted", "", ""),
    "Stopped": ("Cleared", "Stopped", ""),
    "Idle": ("Cleared", "Running", "Idle"),
    "Execute": ("Cleared", "Running", "Execute"),
    "Held": ("Cleared", "Running", "Held"),
    "Suspended": ("Cleared", "Running", "Suspended"),
    "Complete": ("Cleared", "Running", "Complete"),
}

# (state machine, PackML method) -> the process command it sends
COMMANDS: dict[tuple[str, str], Cmd] = {
    ("BaseStateMachine", "Abort"): Cmd.ABORT,
    ("BaseStateMachine", "Clear"): Cmd.CLEAR,
    ("MachineState", "Stop"): Cmd.ABORT,  # the process's abort ends the job in Stopped
    ("MachineState", "Reset"): Cmd.RESET,
    ("ExecuteState", "Start"): Cmd.START,
    ("ExecuteState", "Hold"): Cmd.PAUSE,
    ("ExecuteState", "Unhold"): Cmd.RESUME,
    ("ExecuteState", "Suspend"): Cmd.TELEOP,  # teleop is Suspended: the job waits on the operator
    ("ExecuteState", "Unsuspend"): Cmd.RESUME,
    ("ExecuteState", "Reset"): Cmd.RESET,  # Complete -> Idle
}
VENDOR_COMMANDS: dict[str, Cmd] = {"Step": Cmd.STEP, "Rewind": Cmd.REWIND}
UNSUPPORTED = (("ExecuteState", "ToComplete"),)  # a job completes by itself

_OPTIONAL = ua.NodeId(ua.ObjectIds.ModellingRule_Optional)


async def complete(server: Server, node: Node, type_node: Node) -> None:
    """Instantiate every optional child ``type_node`` (and its supertypes) declares that ``node`` lacks; the same for
    each object child, by its own type definition."""
    have = {(await c.read_browse_name()).to_string(): c for c in await node.get_children()}
    for t in await get_node_supertypes(type_node, includeitself=True):
        for decl in await t.get_children():
            name = await decl.read_browse_name()
            rule = await decl.get_referenced_nodes(refs=ua.ObjectIds.HasModellingRule)
            if rule and rule[0].nodeid == _OPTIONAL and name.to_string() not in have:
                made = await instantiate(node, decl, bname=name, idx=node.nodeid.NamespaceIndex)
                have[name.to_string()] = server.get_node(made[0])
    for child in have.values():
        if await child.read_node_class() == ua.NodeClass.Object:
            td = await child.read_type_definition()
            if td is not None and td.NamespaceIndex != 0:  # PackML's own object types; the base ones are complete
                await complete(server, child, server.get_node(td))


@dataclass
class StateMachine:
    """One of the three nested state machines: its node, its CurrentState variable and the states it can be in."""

    node: Node
    current: Node
    current_id: Node
    current_number: Node
    states: dict[str, tuple[ua.NodeId, int]]  # state name -> (the state node in the type, its PackML number)


@dataclass
class CellNodes:
    """The nodes the service writes and the methods it serves."""

    root: Node
    ns: int  # our namespace
    machines: dict[str, StateMachine]
    methods: dict[tuple[str, str], Node]
    admin: dict[str, Node]
    status: dict[str, Node]
    vendor: dict[str, Node]


async def _states_of(server: Server, type_id: ua.NodeId) -> dict[str, tuple[ua.NodeId, int]]:
    out: dict[str, tuple[ua.NodeId, int]] = {}
    for t in await get_node_supertypes(server.get_node(type_id), includeitself=True):
        for child in await t.get_children():
            td = await child.read_type_definition()
            if td not in (ua.NodeId(ua.ObjectIds.StateType), ua.NodeId(ua.ObjectIds.InitialStateType)):
                continue
            number = await child.get_child("0:StateNumber")
            out[(await child.read_browse_name()).Name] = (child.nodeid, int(await number.read_value()))
    return out


async def build(server: Server) -> CellNodes:
    """Import the PackML model and create the cell's object; returns the nodes the service drives."""
    await server.import_xml(str(NODESET))
    await server.load_data_type_definitions()  # ua.PackMLCountDataType, ua.PackMLAlarmDataType, ...
    pns = await server.get_namespace_index(PACKML_URI)
    ns = await server.register_namespace(CELL_URI)
    base_type = server.get_node(ua.NodeId(BASE_OBJECT_TYPE, pns))
    root = await server.nodes.objects.add_object(ua.NodeId(0, ns), ua.QualifiedName("PanelCell", ns),
                                                 objecttype=base_type.nodeid,
                                                 instantiate_optional=True)
    await complete(server, root, base_type)

    base = await root.get_child(f"{pns}:BaseStateMachine")
    machine = await base.get_child(f"{pns}:MachineState")
    execute = await machine.get_child(f"{pns}:ExecuteState")
    machines: dict[str, StateMachine] = {}
    methods: dict[tuple[str, str], Node] = {}
    for name, node in (("BaseStateMachine", base), ("MachineState", machine), ("ExecuteState", execute)):
        current = await node.get_child("0:CurrentState")
        current_id = await current.get_child("0:Id")
        try:
            number = await current.get_child("0:Number")
        except ua.UaError:  # optional in FiniteStateVariableType; PackML's state numbers are what clients read
            number = await current.add_property(ua.NodeId(0, ns), ua.QualifiedName("Number", 0),
                                                ua.Variant(0, ua.VariantType.UInt32))
        machines[name] = StateMachine(node, current, current_id, number,
                                      await _states_of(server, await node.read_type_definition()))
        for child in await node.get_children(refs=ua.ObjectIds.HasComponent, nodeclassmask=ua.NodeClass.Method):
            methods[(name, (await child.read_browse_name()).Name)] = child
    admin = {(await c.read_browse_name()).Name: c for c in await (await root.get_child(f"{pns}:Admin")).get_children()}
    status = {(await c.read_browse_name()).Name: c
              for c in await (await root.get_child(f"{pns}:Status")).get_children()}
    vendor = {}
    for name, value, kind in (
        ("ProcessState", "", ua.VariantType.String), ("CurrentStep", "", ua.VariantType.String),
        ("StepIndex", 0, ua.VariantType.Int32), ("StepCount", 0, ua.VariantType.Int32),
        ("JobId", "", ua.VariantType.String), ("JobProgress", 0.0, ua.VariantType.Double),
        ("Reason", "", ua.VariantType.String), ("Mode", "", ua.VariantType.String),
        ("ProcessAlive", False, ua.VariantType.Boolean), ("LastCommandResult", "", ua.VariantType.String),
        ("PanelRecords", "[]", ua.VariantType.String),
    ):
        vendor[name] = await root.add_variable(ua.NodeId(0, ns), ua.QualifiedName(name, ns), ua.Variant(value, kind))
    await (await root.get_child(f"{pns}:PackMLVersion")).write_value("1.01")  # the nodeset's model version
    await (await root.get_child(f"{pns}:TagID")).write_value("PanelCell")
    return CellNodes(root, ns, machines, methods, admin, status, vendor)
