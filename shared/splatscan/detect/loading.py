"""Loading OWLv2 (a transformers folder) and SAM (a segment-anything state-dict checkpoint)
offline, with errors that name the file and say what is wrong with it.

SAM's architecture comes from, in this order: ``sam_type`` when it is vit_h/vit_l/vit_b
(segment-anything's ``sam_model_registry``); the sidecar config ``<checkpoint stem>.json``
(``{"format": "splatscan-sam-config/1", "encoder_embed_dim": ..., ...}``, for small custom
SAMs such as the test models of ``splatscan.detect.tiny``); else the registry type whose
image-encoder width matches the checkpoint's (768 → vit_b, 1024 → vit_l, 1280 → vit_h).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable
from dataclasses import dataclass, fields
from functools import partial
from pathlib import Path
from typing import Any, cast

from splatscan.errors import FormatError, InputError

SAM_CONFIG_FORMAT = "splatscan-sam-config/1"
SAM_TYPES = ("vit_h", "vit_l", "vit_b")
_PATCH_KEY = "image_encoder.patch_embed.proj.weight"
_SAM_WIDTH = {1280: "vit_h", 1024: "vit_l", 768: "vit_b"}
SAM_FILES = {"vit_h": "sam_vit_h_4b8939.pth", "vit_l": "sam_vit_l_0b3195.pth", "vit_b": "sam_vit_b_01ec64.pth"}
OWLV2_HINT = ("download google/owlv2-large-patch14-ensemble from the Hugging Face hub into a folder "
              "(docs/detection.md) and pass that folder")


@dataclass(frozen=True)
class SamArch:
    """The dimensions of a SAM model (segment-anything's ``_build_sam`` with everything open)."""

    encoder_embed_dim: int
    encoder_depth: int
    encoder_num_heads: int
    encoder_global_attn_indexes: tuple[int, ...]
    image_size: int = 1024
    prompt_embed_dim: int = 256
    window_size: int = 14
    decoder_mlp_dim: int = 2048
    decoder_num_heads: int = 8
    iou_head_hidden_dim: int = 256


def build_sam(arch: SamArch):
    """An untrained ``segment_anything.modeling.Sam`` of the given dimensions."""
    import torch
    from segment_anything.modeling import ImageEncoderViT, MaskDecoder, PromptEncoder, Sam, TwoWayTransformer

    patch = 16
    emb = arch.image_size // patch
    return Sam(
        image_encoder=ImageEncoderViT(
            depth=arch.encoder_depth, embed_dim=arch.encoder_embed_dim, img_size=arch.image_size, mlp_ratio=4,
            norm_layer=partial(torch.nn.LayerNorm, eps=1e-6), num_heads=arch.encoder_num_heads, patch_size=patch,
            qkv_bias=True, use_rel_pos=True, global_attn_indexes=tuple(arch.encoder_global_attn_indexes),
            window_size=arch.window_size, out_chans=arch.prompt_embed_dim),
        prompt_encoder=PromptEncoder(embed_dim=arch.prompt_embed_dim, image_embedding_size=(emb, emb),
                                     input_image_size=(arch.image_size, arch.image_size), mask_in_chans=16),
        mask_decoder=MaskDecoder(
            num_multimask_outputs=3,
            transformer=TwoWayTransformer(depth=2, embedding_dim=arch.prompt_embed_dim, mlp_dim=arch.decoder_mlp_dim,
                                          num_heads=arch.decoder_num_heads),
            transformer_dim=arch.prompt_embed_dim, iou_head_depth=3, iou_head_hidden_dim=arch.iou_head_hidden_dim),
        pixel_mean=[123.675, 116.28, 103.53],
        pixel_std=[58.395, 57.12, 57.375],
    )


def read_sam_config(path: Path) -> SamArch:
    try:
        doc = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(path, f"not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != SAM_CONFIG_FORMAT:
        raise FormatError(path, f"format is {doc.get('format') if isinstance(doc, dict) else doc!r}",
                          field="format", expected=f"'{SAM_CONFIG_FORMAT}'")
    names = {f.name for f in fields(SamArch)}
    unknown = sorted(set(doc) - names - {"format"})
    if unknown:
        raise FormatError(path, f"unknown key(s) {unknown}", expected=f"keys among {sorted(names)}")
    kwargs = {k: v for k, v in doc.items() if k in names}
    for k, v in kwargs.items():
        ok = (isinstance(v, list) and all(isinstance(i, int) for i in v)) if k == "encoder_global_attn_indexes" \
            else (isinstance(v, int) and not isinstance(v, bool) and v > 0)
        if not ok:
            raise FormatError(path, f"value {v!r}", field=k, expected="a positive integer" if k !=
                              "encoder_global_attn_indexes" else "a list of layer indices")
    try:
        arch = SamArch(**kwargs)
    except TypeError as exc:
        raise FormatError(path, f"incomplete SAM config ({exc})") from exc
    return SamArch(**{**kwargs, "encoder_global_attn_indexes": tuple(arch.encoder_global_attn_indexes)})


def _read_state_dict(path: Path) -> dict:
    import torch

    if not path.is_file():
        raise InputError(f"SAM checkpoint {path} not found; download {SAM_FILES['vit_h']} from the "
                         "segment-anything repository (docs/detection.md) and pass its path with --sam")
    try:
        sd = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # unpickling errors come in many types
        raise FormatError(path, f"cannot be read as a PyTorch checkpoint ({type(exc).__name__}: {exc})",
                          expected="a SAM state dict saved with torch.save") from exc
    if isinstance(sd, dict) and isinstance(sd.get("model"), dict) and _PATCH_KEY not in sd:
        sd = sd["model"]  # some re-saved checkpoints wrap the weights
    if not isinstance(sd, dict) or not all(isinstance(k, str) for k in sd):
        raise FormatError(path, f"holds a {type(sd).__name__}", expected="a state dict {parameter name: tensor}")
    return sd


def sam_arch_for(checkpoint: str | Path, sam_type: str = "auto",
                 state_dict: dict | None = None) -> tuple[str, Callable[[], Any]]:
    """(description, builder) for the checkpoint: builder() returns an untrained Sam."""
    path = Path(checkpoint)
    if sam_type not in SAM_TYPES + ("auto",):
        raise InputError(f"--sam-type {sam_type!r}: expected one of {', '.join(SAM_TYPES)} or auto")
    sidecar = path.with_suffix(".json")
    if sam_type == "auto" and sidecar.is_file():
        arch = read_sam_config(sidecar)
        return f"custom SAM ({sidecar.name})", partial(build_sam, arch)
    if sam_type == "auto":
        sd = state_dict if state_dict is not None else _read_state_dict(path)
        w = sd.get(_PATCH_KEY)
        width = int(w.shape[0]) if w is not None and hasattr(w, "shape") else None
        if width not in _SAM_WIDTH:
            raise FormatError(path, f"cannot tell the SAM type (image encoder width {width})",
                              field=_PATCH_KEY, expected="768 (vit_b), 1024 (vit_l) or 1280 (vit_h)",
                              hint=f"pass --sam-type, or put a {SAM_CONFIG_FORMAT} config at {sidecar}")
        sam_type = _SAM_WIDTH[width]
    from segment_anything import sam_model_registry

    return sam_type, sam_model_registry[sam_type]


def load_sam(checkpoint: str | Path, sam_type: str = "auto", device: str = "cpu"):
    """A SAM model in eval mode on ``device`` with the checkpoint's weights; raises FormatError
    listing missing/unexpected/mis-shaped keys when the checkpoint does not fit the type."""
    path = Path(checkpoint)
    sd = _read_state_dict(path)
    kind, builder = sam_arch_for(path, sam_type, sd)
    sam = builder()
    expected = sam.state_dict()
    missing = [k for k in expected if k not in sd]
    unexpected = [k for k in sd if k not in expected]
    shapes = [f"{k} {list(sd[k].shape)} vs {list(v.shape)}" for k, v in expected.items()
              if k in sd and hasattr(sd[k], "shape") and tuple(sd[k].shape) != tuple(v.shape)]
    if missing or unexpected or shapes:
        w = sd.get(_PATCH_KEY)
        guess = _SAM_WIDTH.get(int(w.shape[0])) if w is not None and hasattr(w, "shape") else None
        parts = [f"does not fit {kind}"]
        if missing:
            parts.append(f"{len(missing)} missing key(s), e.g. {missing[:3]}")
        if unexpected:
            parts.append(f"{len(unexpected)} unexpected key(s), e.g. {unexpected[:3]}")
        if shapes:
            parts.append(f"{len(shapes)} key(s) of another shape (checkpoint vs model), e.g. {shapes[:2]}")
        hint = f"the weights look like {guess}; pass --sam-type {guess} or auto" if guess and guess != kind \
            else "is this a segment-anything SAM checkpoint (sam_vit_h_4b8939.pth)?"
        raise FormatError(path, "; ".join(parts), hint=hint)
    sam.load_state_dict(sd)
    return sam.to(device).eval()


def load_owlv2(folder: str | Path, device: str = "cpu"):
    """(Owlv2Processor, Owlv2ForObjectDetection in eval mode) from a local folder, offline."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"OWLv2 folder {folder} not found; {OWLV2_HINT}")
    cfg_path = folder / "config.json"
    if not cfg_path.is_file():
        raise FormatError(cfg_path, "file not found", hint=OWLV2_HINT)
    try:
        cfg = json.loads(cfg_path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(cfg_path, f"not valid JSON ({exc})") from exc
    if cfg.get("model_type") != "owlv2":
        raise FormatError(cfg_path, f"model_type is {cfg.get('model_type')!r}", field="model_type",
                          expected="'owlv2' (an OWLv2 checkpoint, not OWL-ViT v1)", hint=OWLV2_HINT)
    from transformers import Owlv2ForObjectDetection, Owlv2Processor

    try:
        processor = Owlv2Processor.from_pretrained(folder, local_files_only=True)
    except Exception as exc:
        raise FormatError(folder, f"cannot load the OWLv2 processor ({type(exc).__name__}: {exc})",
                          expected="preprocessor_config.json and the CLIP tokenizer files "
                                   "(tokenizer.json or vocab.json + merges.txt)", hint=OWLV2_HINT) from exc
    weights = [p for p in ("model.safetensors", "pytorch_model.bin", "model.safetensors.index.json",
                           "pytorch_model.bin.index.json") if (folder / p).is_file()]
    if not weights:
        raise FormatError(folder, "no weights file", expected="model.safetensors or pytorch_model.bin",
                          hint=OWLV2_HINT)
    from transformers.utils import logging as hf_logging

    level = hf_logging.get_verbosity()
    hf_logging.set_verbosity_error()  # we report missing/mismatched keys ourselves, briefly
    try:
        # output_loading_info: (model, {"missing_keys": [...], "unexpected_keys": [...], "mismatched_keys": [...]})
        model, info = cast("tuple[Owlv2ForObjectDetection, dict[str, list]]", Owlv2ForObjectDetection.from_pretrained(
            folder, local_files_only=True, output_loading_info=True, ignore_mismatched_sizes=True))
    except Exception as exc:
        raise FormatError(folder / weights[0], f"cannot load the OWLv2 weights ({type(exc).__name__}: {exc})",
                          hint=OWLV2_HINT) from exc
    finally:
        hf_logging.set_verbosity(level)
    # position_ids are buffers older hub checkpoints may lack; transformers rebuilds them
    missing = [k for k in (info.get("missing_keys") or []) if not k.endswith("position_ids")]
    mismatched = [str(m) for m in (info.get("mismatched_keys") or [])]
    unexpected = list(info.get("unexpected_keys") or [])
    if missing or mismatched:
        raise FormatError(folder / weights[0], f"weights do not fit config.json: {len(missing)} missing key(s) "
                          f"{missing[:3]}, {len(mismatched)} of another shape {mismatched[:2]}, "
                          f"{len(unexpected)} unexpected {unexpected[:3]}",
                          hint="config.json and the weights must come from the same checkpoint")
    if unexpected:
        warnings.warn(f"{folder / weights[0]}: {len(unexpected)} unexpected key(s) ignored, e.g. {unexpected[:3]}",
                      stacklevel=2)
    return processor, model.to(device).eval()
