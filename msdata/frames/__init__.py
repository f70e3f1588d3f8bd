"""Head and vehicle frames: orientation w.r.t. the earth vertical and the vehicle, head roll, head ω,
and the gravito-inertial acceleration (GIA) in head axes.

All rotations are SciPy ``Rotation`` objects (or (n, 4) scalar-last quaternion arrays with NaN rows
for missing samples) named ``target_from_source``. Axes: vehicle and head x forward, y left, z up;
earth ENU. Roll φ is the third angle of the intrinsic Z-Y-X (yaw-pitch-roll) decomposition of
``earth_from_body``: the rotation of the body's y axis about its own x axis away from the horizontal,
φ > 0 = right-hand about +x = right side down, left side up (``docs/session.md`` §4).

Chain for a head orientation sensor whose file gives ``reference_from_sensor`` (ENU, NWU or NED)::

    earth_from_head = enu_from_reference · reference_from_sensor · flu_from_axes⁻¹ · head_from_sensor⁻¹

(``flu_from_axes`` turns x fwd / y right / z down sensor axes, e.g. InterSense, into x fwd / y left /
z up; ``head_from_sensor`` is the manifest mounting in FLU sensor axes.)

The package, from the top (a module imports only those below it, ``[tool.importlinter]``):

- :mod:`~msdata.frames._head`: the head frames of one role, and of a head rigid with the car;
- :mod:`~msdata.frames._vehicle`: the vehicle frames, the vehicle's speed and course, earth-axis vectors;
  :mod:`~msdata.frames._mounting`: mountings from still periods (and from the drive itself);
- :mod:`~msdata.frames._motion`: angular velocity from an orientation, the head-vehicle heading offset;
  :mod:`~msdata.frames._stills`: still periods;
- :mod:`~msdata.frames._axes`: NaN-aware rotations, roll and yaw, earth reference frames, sensor axes.
"""

from __future__ import annotations

from msdata.frames._axes import (
    GRAVITY_M_S2,
    body_vectors,
    compose,
    earth_from_body,
    enu_from_reference,
    flu_from_axes,
    invert,
    roll_angle,
    rotate,
    yaw_angle,
)
from msdata.frames._axes import FloatArray as FloatArray
from msdata.frames._head import HeadFrames, compute_head_frames, compute_rigid_head_frames
from msdata.frames._motion import angular_velocity_from_orientation, estimate_heading_offset
from msdata.frames._mounting import MountingEstimate, estimate_mounting
from msdata.frames._stills import Span as Span
from msdata.frames._stills import detect_still, detect_stills
from msdata.frames._vehicle import (
    VehicleFrames,
    compute_vehicle_frames,
    course_heading,
    earth_vectors_to_sensor,
    earth_vectors_to_vehicle,
    vehicle_speed,
)

__all__ = [
    "GRAVITY_M_S2",
    "HeadFrames",
    "MountingEstimate",
    "VehicleFrames",
    "angular_velocity_from_orientation",
    "body_vectors",
    "compose",
    "compute_head_frames",
    "compute_rigid_head_frames",
    "compute_vehicle_frames",
    "course_heading",
    "detect_still",
    "detect_stills",
    "earth_from_body",
    "earth_vectors_to_sensor",
    "earth_vectors_to_vehicle",
    "enu_from_reference",
    "estimate_heading_offset",
    "estimate_mounting",
    "flu_from_axes",
    "invert",
    "roll_angle",
    "rotate",
    "vehicle_speed",
    "yaw_angle",
]
