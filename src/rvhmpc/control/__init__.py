"""The UAV control architecture of Sec. IV (Fig. 4): joint horizon over three axes, thrust and rates, yaw PD."""

from rvhmpc.control.architecture import ControlOutput, UAVController, axis_inputs_to_command, axis_states

__all__ = ["ControlOutput", "UAVController", "axis_inputs_to_command", "axis_states"]
