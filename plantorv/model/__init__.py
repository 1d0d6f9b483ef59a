"""Frozen value types shared by every layer (pydantic v2)."""

from plantorv.model.camera import CameraIntrinsics as CameraIntrinsics
from plantorv.model.frame import RGBDFrame as RGBDFrame
from plantorv.model.mask import RLEMask as RLEMask
from plantorv.model.rig import RGBDRig as RGBDRig
from plantorv.model.scene import SCHEMA_VERSION as SCHEMA_VERSION
from plantorv.model.scene import ImageSize as ImageSize
from plantorv.model.scene import ObjectAttributes as ObjectAttributes
from plantorv.model.scene import Plane as Plane
from plantorv.model.scene import Provenance as Provenance
from plantorv.model.scene import Scene as Scene
from plantorv.model.scene import SceneObject as SceneObject
from plantorv.model.transform import Transform as Transform

__all__ = [
    "SCHEMA_VERSION",
    "CameraIntrinsics",
    "ImageSize",
    "ObjectAttributes",
    "Plane",
    "Provenance",
    "RGBDFrame",
    "RGBDRig",
    "RLEMask",
    "Scene",
    "SceneObject",
    "Transform",
]
