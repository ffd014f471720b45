"""RTDE wire facts shared by the driver's client and the emulator's server (port 30004).

All data is big-endian. A package is ``>HB`` (size including the 3-byte header, command byte)
and a payload. Protocol version 2: ``O`` carries the output frequency (``>d``) before the
comma-separated names and its reply starts with the recipe id (``>B``). Unknown names are
answered ``NOT_FOUND``, input names another client holds ``IN_USE``.
"""

from __future__ import annotations

import struct
from typing import Any

RTDE_PORT = 30004
HEADER = struct.Struct(">HB")
PROTOCOL_VERSION = 2

REQUEST_PROTOCOL_VERSION = ord("V")
GET_URCONTROL_VERSION = ord("v")
TEXT_MESSAGE = ord("M")
DATA_PACKAGE = ord("U")
CONTROL_PACKAGE_SETUP_OUTPUTS = ord("O")
CONTROL_PACKAGE_SETUP_INPUTS = ord("I")
CONTROL_PACKAGE_START = ord("S")
CONTROL_PACKAGE_PAUSE = ord("P")
COMMANDS = {REQUEST_PROTOCOL_VERSION, GET_URCONTROL_VERSION, TEXT_MESSAGE, DATA_PACKAGE,
            CONTROL_PACKAGE_SETUP_OUTPUTS, CONTROL_PACKAGE_SETUP_INPUTS, CONTROL_PACKAGE_START,
            CONTROL_PACKAGE_PAUSE}

#: RTDE type name -> struct format of one value
TYPE_FORMATS = {
    "BOOL": "?", "UINT8": "B", "UINT32": "I", "UINT64": "Q", "INT32": "i", "DOUBLE": "d",
    "VECTOR3D": "3d", "VECTOR6D": "6d", "VECTOR6INT32": "6i", "VECTOR6UINT32": "6I",
}
NOT_FOUND = "NOT_FOUND"
IN_USE = "IN_USE"

_V6 = "VECTOR6D"
#: output variables a controller serves (name -> type); registers are added below
OUTPUTS: dict[str, str] = {
    "timestamp": "DOUBLE", "target_q": _V6, "target_qd": _V6, "target_qdd": _V6,
    "target_current": _V6, "target_moment": _V6, "actual_q": _V6, "actual_qd": _V6,
    "actual_current": _V6, "joint_control_output": _V6, "actual_TCP_pose": _V6,
    "actual_TCP_speed": _V6, "actual_TCP_force": _V6, "target_TCP_pose": _V6,
    "target_TCP_speed": _V6, "actual_digital_input_bits": "UINT64", "joint_temperatures": _V6,
    "actual_execution_time": "DOUBLE", "robot_mode": "INT32", "joint_mode": "VECTOR6INT32",
    "safety_mode": "INT32", "safety_status": "INT32", "actual_tool_accelerometer": "VECTOR3D",
    "speed_scaling": "DOUBLE", "target_speed_fraction": "DOUBLE", "actual_momentum": "DOUBLE",
    "actual_main_voltage": "DOUBLE", "actual_robot_voltage": "DOUBLE",
    "actual_robot_current": "DOUBLE", "actual_joint_voltage": _V6,
    "actual_digital_output_bits": "UINT64", "runtime_state": "UINT32",
    "elbow_position": "VECTOR3D", "elbow_velocity": "VECTOR3D", "robot_status_bits": "UINT32",
    "safety_status_bits": "UINT32", "analog_io_types": "UINT32",
    "standard_analog_input0": "DOUBLE", "standard_analog_input1": "DOUBLE",
    "standard_analog_output0": "DOUBLE", "standard_analog_output1": "DOUBLE",
    "io_current": "DOUBLE", "euromap67_input_bits": "UINT32", "euromap67_output_bits": "UINT32",
    "euromap67_24V_voltage": "DOUBLE", "euromap67_24V_current": "DOUBLE", "tool_mode": "UINT32",
    "tool_analog_input_types": "UINT32", "tool_analog_input0": "DOUBLE",
    "tool_analog_input1": "DOUBLE", "tool_output_voltage": "INT32", "tool_output_current": "DOUBLE",
    "tool_temperature": "DOUBLE", "tcp_force_scalar": "DOUBLE",
    "output_bit_registers0_to_31": "UINT32", "output_bit_registers32_to_63": "UINT32",
    "input_bit_registers0_to_31": "UINT32", "input_bit_registers32_to_63": "UINT32",
    "tool_output_mode": "UINT8", "tool_digital_output0_mode": "UINT8",
    "tool_digital_output1_mode": "UINT8", "payload": "DOUBLE", "payload_cog": "VECTOR3D",
    "payload_inertia": _V6, "script_control_line": "UINT32", "ft_raw_wrench": _V6,
    "joint_position_deviation_ratio": "DOUBLE", "collision_detection_ratio": "DOUBLE",
    "time_scale_source": "INT32",
}
#: input variables a client may set (name -> type)
INPUTS: dict[str, str] = {
    "speed_slider_mask": "UINT32", "speed_slider_fraction": "DOUBLE",
    "standard_digital_output_mask": "UINT8", "standard_digital_output": "UINT8",
    "configurable_digital_output_mask": "UINT8", "configurable_digital_output": "UINT8",
    "tool_digital_output_mask": "UINT8", "tool_digital_output": "UINT8",
    "standard_analog_output_mask": "UINT8", "standard_analog_output_type": "UINT8",
    "standard_analog_output_0": "DOUBLE", "standard_analog_output_1": "DOUBLE",
    "input_bit_registers0_to_31": "UINT32", "input_bit_registers32_to_63": "UINT32",
    "external_force_torque": _V6,
}
for _i in range(48):
    for _kind, _type in (("int", "INT32"), ("double", "DOUBLE")):
        OUTPUTS[f"output_{_kind}_register_{_i}"] = _type
        OUTPUTS[f"input_{_kind}_register_{_i}"] = _type
        INPUTS[f"input_{_kind}_register_{_i}"] = _type
for _i in range(64, 128):
    OUTPUTS[f"output_bit_register_{_i}"] = "BOOL"
    OUTPUTS[f"input_bit_register_{_i}"] = "BOOL"
    INPUTS[f"input_bit_register_{_i}"] = "BOOL"

#: outputs that only exist from a controller version on ((major, minor) of e-Series)
VERSION_GATED = {"ft_raw_wrench": (5, 9), "payload": (5, 11), "payload_cog": (5, 11),
                 "payload_inertia": (5, 11)}

# robot_mode, safety_mode, runtime_state values
ROBOT_MODE_NAMES = {-1: "NO_CONTROLLER", 0: "DISCONNECTED", 1: "CONFIRM_SAFETY", 2: "BOOTING",
                    3: "POWER_OFF", 4: "POWER_ON", 5: "IDLE", 6: "BACKDRIVE", 7: "RUNNING",
                    8: "UPDATING_FIRMWARE"}
SAFETY_MODE_NAMES = {1: "NORMAL", 2: "REDUCED", 3: "PROTECTIVE_STOP", 4: "RECOVERY",
                     5: "SAFEGUARD_STOP", 6: "SYSTEM_EMERGENCY_STOP", 7: "ROBOT_EMERGENCY_STOP",
                     8: "VIOLATION", 9: "FAULT", 10: "VALIDATE_JOINT_ID", 11: "UNDEFINED_SAFETY_MODE",
                     12: "AUTOMATIC_MODE_SAFEGUARD_STOP", 13: "SYSTEM_THREE_POSITION_ENABLING_STOP"}
RUNTIME_STATE_NAMES = {0: "STOPPING", 1: "STOPPED", 2: "PLAYING", 3: "PAUSING", 4: "PAUSED",
                       5: "RESUMING"}
ROBOT_MODE_RUNNING = 7
SAFETY_NORMAL = 1
SAFETY_PROTECTIVE_STOP = 3
RUNTIME_PLAYING = 2
# safety_status_bits
SAFETY_BIT_NORMAL = 0
SAFETY_BIT_REDUCED = 1
SAFETY_BIT_PROTECTIVE_STOP = 2
SAFETY_BIT_RECOVERY = 3
SAFETY_BIT_SAFEGUARD_STOP = 4
SAFETY_BIT_SYSTEM_ESTOP = 5
SAFETY_BIT_ROBOT_ESTOP = 6
SAFETY_BIT_EMERGENCY_STOPPED = 7
SAFETY_BIT_VIOLATION = 8
SAFETY_BIT_FAULT = 9
SAFETY_BIT_STOPPED_DUE_TO_SAFETY = 10
# robot_status_bits
ROBOT_BIT_POWER_ON = 0
ROBOT_BIT_PROGRAM_RUNNING = 1


def struct_of(types: list[str]) -> struct.Struct:
    """The struct that packs one data package's values (after the recipe id) of ``types``."""
    return struct.Struct(">" + "".join(TYPE_FORMATS[t] for t in types))


def pack(command: int, payload: bytes = b"") -> bytes:
    """One RTDE package: header + payload."""
    return HEADER.pack(HEADER.size + len(payload), command) + payload


def flatten(types: list[str], values: list[Any]) -> list[Any]:
    """Values of a recipe flattened for ``struct_of(types).pack`` (vectors spread out)."""
    out: list[Any] = []
    for t, v in zip(types, values, strict=True):
        if t.startswith("VECTOR"):
            out.extend(v)
        else:
            out.append(v)
    return out


def unflatten(types: list[str], flat: tuple[object, ...]) -> list[object]:
    """Inverse of :func:`flatten`: one value (or tuple for vectors) per recipe entry."""
    out: list[object] = []
    i = 0
    for t in types:
        n = {"VECTOR3D": 3, "VECTOR6D": 6, "VECTOR6INT32": 6, "VECTOR6UINT32": 6}.get(t, 1)
        out.append(flat[i] if n == 1 else tuple(flat[i:i + n]))
        i += n
    return out
