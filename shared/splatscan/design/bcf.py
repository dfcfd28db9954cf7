"""BCF 3.0 (BIM Collaboration Format) of the deviations, written and read back.

One topic per deviation (``displaced``, ``other_type``, ``missing``, ``not_in_design``): a folder
``<topic guid>/`` with ``markup.bcf`` (Topic with Title, Labels = the status, Description,
a Comment, one ViewPoint) and ``viewpoint.bcfv`` (the element's IFC GlobalId selected and
coloured, a perspective camera looking at the place from 2.5 m away towards the nearest capture
camera and 0.5 m above it, in the design model's coordinates), plus ``bcf.version`` (3.0), ``extensions.xml``
and ``project.bcfp`` at the root.
Written with zipfile and xml.etree; ``read_bcf`` is the reader the tests use to check it."""

from __future__ import annotations

import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np

from splatscan.errors import FormatError

BCF_VERSION = "3.0"
DEVIATIONS = ("displaced", "other_type", "missing", "not_in_design")
COLOURS = {"displaced": "FFFFA500", "other_type": "FFFF00FF", "missing": "FFFF0000", "not_in_design": "FF0080FF"}
NAMESPACE = uuid.UUID("6f1d5a4e-8f7b-4b8e-9a51-2d3c9e7f0b44")


def _sub(parent, tag: str, text=None, **attrib):
    el = ET.SubElement(parent, tag, {k: str(v) for k, v in attrib.items()})
    if text is not None:
        el.text = str(text)
    return el


def _xml(root) -> bytes:
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def _xyz(parent, tag: str, v) -> None:
    el = _sub(parent, tag)
    for k, x in zip("XYZ", v, strict=False):
        _sub(el, k, f"{float(x):.4f}")


def _viewpoint(guid: str, component: str, target: np.ndarray, eye, status: str) -> bytes:
    root = ET.Element("VisualizationInfo", Guid=guid)
    comps = _sub(root, "Components")
    _sub(_sub(comps, "Selection"), "Component", IfcGuid=component)
    _sub(comps, "Visibility", DefaultVisibility="true")
    colour = _sub(_sub(comps, "Coloring"), "Color", Color=COLOURS[status])
    _sub(_sub(colour, "Components"), "Component", IfcGuid=component)
    eye = np.asarray(target, float) + np.array([-2.6, -1.5, 1.2]) if eye is None else np.asarray(eye, float)
    cam = _sub(root, "PerspectiveCamera")
    _xyz(cam, "CameraViewPoint", eye)
    direction = np.asarray(target, float) - eye
    _xyz(cam, "CameraDirection", direction / np.linalg.norm(direction))
    _xyz(cam, "CameraUpVector", (0.0, 0.0, 1.0))
    _sub(cam, "FieldOfView", "60")
    _sub(cam, "AspectRatio", "1.5")
    return _xml(root)


def _markup(topic: dict, guid: str, vp_guid: str, date: str, design_name: str) -> bytes:
    root = ET.Element("Markup")
    files = _sub(_sub(root, "Header"), "Files")
    f = _sub(files, "File", IsExternal="true")
    _sub(f, "Filename", design_name)
    t = _sub(root, "Topic", Guid=guid, TopicType="Issue", TopicStatus="Open")
    _sub(t, "Title", topic["title"])
    _sub(_sub(t, "Labels"), "Label", topic["status"])
    _sub(t, "CreationDate", date)
    _sub(t, "CreationAuthor", "SplatScan design check")
    _sub(t, "Description", topic["description"])
    c = _sub(_sub(t, "Comments"), "Comment", Guid=str(uuid.uuid5(NAMESPACE, guid + "/comment")))
    _sub(c, "Date", date)
    _sub(c, "Author", "SplatScan design check")
    _sub(c, "Comment", topic["description"])
    _sub(c, "Viewpoint", Guid=vp_guid)
    vp = _sub(_sub(t, "Viewpoints"), "ViewPoint", Guid=vp_guid)
    _sub(vp, "Viewpoint", "viewpoint.bcfv")
    return _xml(root)


def _extensions() -> bytes:
    root = ET.Element("Extensions")
    for group, item, values in (("TopicTypes", "TopicType", ["Issue"]), ("TopicStatuses", "TopicStatus", ["Open"]),
                                ("TopicLabels", "TopicLabel", list(DEVIATIONS))):
        g = _sub(root, group)
        for v in values:
            _sub(g, item, v)
    return _xml(root)


def write_bcf(path: Path, topics: list[dict], *, project: str, design_name: str, date: str) -> Path:
    """``topics``: {key, status, title, description, component (IFC GlobalId), target (design
    frame xyz), eye (the camera, design frame; None: 3 m off the target)}; ``key`` makes the
    topic's Guid stable across runs."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("bcf.version", _xml(ET.Element("Version", VersionId=BCF_VERSION)))
        z.writestr("extensions.xml", _extensions())
        info = ET.Element("ProjectInfo")
        _sub(_sub(info, "Project", ProjectId=str(uuid.uuid5(NAMESPACE, project))), "Name", project)
        z.writestr("project.bcfp", _xml(info))
        for topic in topics:
            guid = str(uuid.uuid5(NAMESPACE, f"{project}/{topic['key']}"))
            vp_guid = str(uuid.uuid5(NAMESPACE, guid + "/viewpoint"))
            z.writestr(f"{guid}/markup.bcf", _markup(topic, guid, vp_guid, date, design_name))
            z.writestr(f"{guid}/viewpoint.bcfv", _viewpoint(vp_guid, topic["component"], topic["target"],
                                                           topic.get("eye"), topic["status"]))
    tmp.replace(path)
    return path


def _parse(z: zipfile.ZipFile, name: str, path: Path):
    try:
        return ET.fromstring(z.read(name))
    except KeyError as exc:
        raise FormatError(path, f"has no {name}") from exc
    except ET.ParseError as exc:
        raise FormatError(path, f"{name} is not XML ({exc})") from exc


def _need(el, tag: str, path: Path, where: str):
    found = el.find(tag)
    if found is None:
        raise FormatError(path, f"{where} has no {tag}", field=where)
    return found


def _read_topic(z, folder: str, path: Path) -> dict:
    markup = _parse(z, f"{folder}/markup.bcf", path)
    topic = _need(markup, "Topic", path, f"{folder}/markup.bcf")
    if topic.get("Guid") != folder:
        raise FormatError(path, f"Topic Guid {topic.get('Guid')!r} is not its folder's name",
                          field=f"{folder}/markup.bcf")
    vps = topic.findall("Viewpoints/ViewPoint")
    if not vps:
        raise FormatError(path, "topic has no ViewPoint", field=f"{folder}/markup.bcf")
    views = []
    for vp in vps:
        file = _need(vp, "Viewpoint", path, f"{folder}/markup.bcf").text
        info = _parse(z, f"{folder}/{file}", path)
        if info.get("Guid") != vp.get("Guid"):
            raise FormatError(path, "the viewpoint's Guid differs from the markup's", field=f"{folder}/{file}")
        comps = _need(info, "Components", path, f"{folder}/{file}")
        _need(comps, "Visibility", path, f"{folder}/{file} Components")
        camera = _need(info, "PerspectiveCamera", path, f"{folder}/{file}")
        eye = [float(_need(camera, f"CameraViewPoint/{k}", path, f"{folder}/{file}").text) for k in "XYZ"]
        selected = [c.get("IfcGuid") for c in comps.findall("Selection/Component")]
        views.append({"guid": vp.get("Guid"), "components": selected,
                      "camera": eye})
    return {"guid": folder, "title": _need(topic, "Title", path, folder).text,
            "labels": [lab.text for lab in topic.findall("Labels/Label")], "viewpoints": views}


def read_bcf(path: str | Path) -> list[dict]:
    """The topics of a BCF 3.0 zip, each with its labels and viewpoints' selected GlobalIds;
    a file that breaks the layout is refused naming the part."""
    path = Path(path)
    try:
        z = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as exc:
        raise FormatError(path, f"not a zip archive ({exc})") from exc
    with z:
        version = _parse(z, "bcf.version", path)
        if version.tag != "Version" or version.get("VersionId") != BCF_VERSION:
            raise FormatError(path, f"bcf.version says {version.get('VersionId')!r}", expected=f"'{BCF_VERSION}'")
        folders = sorted({n.split("/", 1)[0] for n in z.namelist() if n.endswith("/markup.bcf")})
        return [_read_topic(z, folder, path) for folder in folders]
