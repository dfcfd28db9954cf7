"""Our classes as IFC4 entities and COBie asset types (the classes inspection teams ask for, with their IFC4 entity).

``ifc_class_of(label)`` never fails: a class that is not in the table becomes an
IfcBuildingElementProxy USERDEFINED whose ObjectType is the class name. Where IFC4 has no
enumeration value for a class, the entity's PredefinedType is USERDEFINED and ObjectType
carries ours (e.g. a portable fire extinguisher: IfcFireSuppressionTerminal USERDEFINED
FIREEXTINGUISHER; IFC4's enumeration only has pipework-connected terminals)."""

from __future__ import annotations

import re
from dataclasses import dataclass

FIXED, MOVEABLE = "Fixed", "Moveable"  # the only two values COBie 2.4 accepts for Type.AssetType
PROXY = "IfcBuildingElementProxy"


@dataclass(frozen=True)
class IfcClass:
    entity: str  # IFC4 entity of the occurrence
    predefined_type: str  # an IFC4 enumeration value, or "USERDEFINED"
    object_type: str | None  # ObjectType, set exactly when predefined_type is USERDEFINED
    asset_type: str  # COBie Type.AssetType: "Fixed" or "Moveable"

    @property
    def category(self) -> str:
        """A short text for COBie's Category columns: ``IfcFurniture.CHAIR``."""
        return f"{self.entity}.{self.object_type or self.predefined_type}"


def _c(entity: str, predefined: str, asset_type: str) -> IfcClass:
    """``predefined`` is an IFC4 enumeration value, or our own value (then USERDEFINED)."""
    return IfcClass(entity, predefined, None, asset_type)


def _u(entity: str, object_type: str, asset_type: str) -> IfcClass:
    return IfcClass(entity, "USERDEFINED", object_type, asset_type)


# class name (normalised: lower case, single spaces) -> IFC4 entity, predefined type, AssetType
IFC_CLASSES: dict[str, IfcClass] = {
    # building openings and fixtures
    "door": _c("IfcDoor", "DOOR", FIXED),
    "window": _c("IfcWindow", "WINDOW", FIXED),
    "skylight": _c("IfcWindow", "SKYLIGHT", FIXED),
    # fire safety (IFC4 has no portable extinguisher: USERDEFINED, users.md)
    "fire extinguisher": _u("IfcFireSuppressionTerminal", "FIREEXTINGUISHER", MOVEABLE),
    "hose reel": _c("IfcFireSuppressionTerminal", "HOSEREEL", FIXED),
    "fire hydrant": _c("IfcFireSuppressionTerminal", "FIREHYDRANT", FIXED),
    "hydrant": _c("IfcFireSuppressionTerminal", "FIREHYDRANT", FIXED),
    "sprinkler": _c("IfcFireSuppressionTerminal", "SPRINKLER", FIXED),
    "fire alarm": _c("IfcAlarm", "MANUALPULLBOX", FIXED),  # the pull station of a US corridor
    "call point": _c("IfcAlarm", "BREAKGLASSBUTTON", FIXED),
    "fire alarm bell": _c("IfcAlarm", "BELL", FIXED),
    "smoke detector": _c("IfcSensor", "SMOKESENSOR", FIXED),
    "exit sign": _c("IfcLightFixture", "SECURITYLIGHTING", FIXED),  # illuminated (BDNS)
    # lighting
    "lamp": _c("IfcLightFixture", "POINTSOURCE", FIXED),
    "light": _c("IfcLightFixture", "POINTSOURCE", FIXED),
    "spotlight": _c("IfcLightFixture", "DIRECTIONSOURCE", FIXED),
    # sanitary
    "sink": _c("IfcSanitaryTerminal", "SINK", FIXED),
    "wash basin": _c("IfcSanitaryTerminal", "WASHHANDBASIN", FIXED),
    "toilet": _c("IfcSanitaryTerminal", "TOILETPAN", FIXED),
    "urinal": _c("IfcSanitaryTerminal", "URINAL", FIXED),
    "drinking fountain": _c("IfcSanitaryTerminal", "SANITARYFOUNTAIN", FIXED),
    # audio-visual, communications
    "television": _c("IfcAudioVisualAppliance", "DISPLAY", MOVEABLE),
    "computer monitor": _c("IfcAudioVisualAppliance", "DISPLAY", MOVEABLE),
    "monitor": _c("IfcAudioVisualAppliance", "DISPLAY", MOVEABLE),
    "projector": _c("IfcAudioVisualAppliance", "PROJECTOR", FIXED),
    "camera": _c("IfcAudioVisualAppliance", "CAMERA", FIXED),
    "speaker": _c("IfcAudioVisualAppliance", "SPEAKER", FIXED),
    "telephone": _c("IfcAudioVisualAppliance", "TELEPHONE", MOVEABLE),
    "headphones": _u("IfcAudioVisualAppliance", "HEADPHONES", MOVEABLE),
    "computer": _c("IfcCommunicationsAppliance", "COMPUTER", MOVEABLE),
    "laptop": _c("IfcCommunicationsAppliance", "COMPUTER", MOVEABLE),
    "printer": _c("IfcCommunicationsAppliance", "PRINTER", MOVEABLE),
    "scanner": _c("IfcCommunicationsAppliance", "SCANNER", MOVEABLE),
    "computer keyboard": _u("IfcCommunicationsAppliance", "KEYBOARD", MOVEABLE),
    "computer mouse": _u("IfcCommunicationsAppliance", "MOUSE", MOVEABLE),
    # electric appliances
    "microwave": _c("IfcElectricAppliance", "MICROWAVE", MOVEABLE),
    "refrigerator": _c("IfcElectricAppliance", "REFRIGERATOR", MOVEABLE),
    "oven": _c("IfcElectricAppliance", "ELECTRICCOOKER", FIXED),
    "dishwasher": _c("IfcElectricAppliance", "DISHWASHER", FIXED),
    "photocopier": _c("IfcElectricAppliance", "PHOTOCOPIER", MOVEABLE),
    "vending machine": _c("IfcElectricAppliance", "VENDINGMACHINE", MOVEABLE),
    # furniture
    "chair": _c("IfcFurniture", "CHAIR", MOVEABLE),
    "desk": _c("IfcFurniture", "DESK", MOVEABLE),
    "table": _c("IfcFurniture", "TABLE", MOVEABLE),
    "file cabinet": _c("IfcFurniture", "FILECABINET", MOVEABLE),
    "shelf": _c("IfcFurniture", "SHELF", MOVEABLE),
    "sofa": _c("IfcFurniture", "SOFA", MOVEABLE),
    "bed": _c("IfcFurniture", "BED", MOVEABLE),
    "bench": _u("IfcFurniture", "BENCH", MOVEABLE),
    "cupboard": _u("IfcFurniture", "CUPBOARD", MOVEABLE),
    "whiteboard": _u("IfcFurniture", "WHITEBOARD", FIXED),
    "trash can": _u("IfcFurniture", "WASTEBIN", MOVEABLE),
    # loose items: no IFC4 entity fits; proxies with our name (IFC4.3's IfcSign for posters)
    "poster": _u(PROXY, "POSTER", MOVEABLE),
    "ladder": _u(PROXY, "LADDER", MOVEABLE),
    "bottle": _u(PROXY, "BOTTLE", MOVEABLE),
    "mug": _u(PROXY, "MUG", MOVEABLE),
}


def normalise_class(label: str) -> str:
    """``"Fire_Extinguisher "`` -> ``"fire extinguisher"``."""
    return re.sub(r"[\s_\-]+", " ", str(label)).strip().lower()


def ifc_class_of(label: str) -> IfcClass:
    """The mapping of ``label``; an unknown class is an IfcBuildingElementProxy USERDEFINED with
    ObjectType = the class name (Moveable in COBie)."""
    known = IFC_CLASSES.get(normalise_class(label))
    if known is not None:
        return known
    return IfcClass(PROXY, "USERDEFINED", str(label).strip() or "UNKNOWN", MOVEABLE)


def asset_type_of(label: str) -> str:
    """COBie Type.AssetType of a class: "Fixed" or "Moveable"."""
    return ifc_class_of(label).asset_type
