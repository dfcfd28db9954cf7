"""Tiny OWLv2 and SAM models with random weights, saved exactly the way the real ones are
distributed (a transformers folder; a SAM state-dict ``.pth``). For tests, benchmarks and
checking an install without the multi-GB checkpoints: the loading and inference code paths
are the production ones, only the sizes differ. Their detections are meaningless.

Nothing here downloads anything: the CLIP tokenizer is built from a small byte-level BPE
vocabulary made on the spot (every byte is a token, plus whole-word merges for ``words``).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from splatscan.detect.loading import SAM_CONFIG_FORMAT, SamArch

DEFAULT_WORDS = ("door", "window", "exit", "sign", "fire", "extinguisher", "alarm", "lamp", "chair",
                 "table", "desk", "television", "drinking", "fountain", "trash", "can")


def _bytes_to_unicode() -> dict[int, str]:
    """GPT-2/CLIP's reversible byte -> printable character map."""
    bs = list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) + list(range(ord("®"), ord("ÿ") + 1))
    cs = bs[:]
    n = 0
    for b in range(256):
        if b not in bs:
            bs.append(b)
            cs.append(256 + n)
            n += 1
    return dict(zip(bs, [chr(c) for c in cs], strict=False))


def tiny_clip_tokenizer(words: tuple[str, ...] = DEFAULT_WORDS):
    """A CLIPTokenizer over a small vocabulary: all bytes, all bytes + '</w>', and merges that
    make each of ``words`` a single token (so class names stay short)."""
    from transformers import CLIPTokenizer

    chars = list(_bytes_to_unicode().values())
    vocab: dict[str, int] = {}
    for tok in chars + [c + "</w>" for c in chars]:
        vocab.setdefault(tok, len(vocab))
    merges: list[tuple[str, str]] = []
    for word in words:
        parts = list(word[:-1]) + [word[-1] + "</w>"]
        while len(parts) > 1:  # left-to-right merges: ((d o) o) r</w>
            a, b = parts[0], parts[1]
            if (a, b) not in merges:
                merges.append((a, b))
            vocab.setdefault(a + b, len(vocab))
            parts = [a + b] + parts[2:]
    for special in ("<|startoftext|>", "<|endoftext|>"):
        vocab.setdefault(special, len(vocab))
    # tokenizers' BPE takes the merges as (a, b) pairs; transformers annotates them as "a b" strings
    return CLIPTokenizer(vocab=vocab, merges=merges, model_max_length=16)  # type: ignore[arg-type]


def make_tiny_owlv2(out_dir: str | Path, *, image_size: int = 96, patch_size: int = 16, hidden: int = 32,
                    layers: int = 2, heads: int = 2, seed: int = 0, words: tuple[str, ...] = DEFAULT_WORDS) -> Path:
    """A random-weight ``Owlv2ForObjectDetection`` + ``Owlv2Processor`` saved with
    ``save_pretrained`` into ``out_dir`` (config.json, model.safetensors, preprocessor and
    tokenizer files), like google/owlv2-large-patch14-ensemble."""
    import torch
    from transformers import Owlv2Config, Owlv2ForObjectDetection, Owlv2ImageProcessor, Owlv2Processor

    out = Path(out_dir)
    tok = tiny_clip_tokenizer(words)
    text = dict(vocab_size=len(tok), hidden_size=hidden, intermediate_size=2 * hidden, num_hidden_layers=layers,
                num_attention_heads=heads, max_position_embeddings=16, bos_token_id=tok.bos_token_id,
                eos_token_id=tok.eos_token_id, pad_token_id=tok.pad_token_id)
    vision = dict(hidden_size=hidden, intermediate_size=2 * hidden, num_hidden_layers=layers,
                  num_attention_heads=heads, image_size=image_size, patch_size=patch_size)
    config = Owlv2Config(text_config=text, vision_config=vision, projection_dim=hidden)
    torch.manual_seed(seed)
    model = Owlv2ForObjectDetection(config).eval()
    with torch.no_grad():  # small box deltas around the patch-grid prior, sizes of ~1/3 of the image
        model.box_head.dense2.weight.normal_(0.0, 0.004)  # its inputs have std ~13
        model.box_head.dense2.bias.copy_(torch.tensor([0.0, 0.0, 1.0, 1.0]))
    model.save_pretrained(out)
    processor = Owlv2Processor(image_processor=Owlv2ImageProcessor(size={"height": image_size, "width": image_size}),
                               tokenizer=tok)
    processor.save_pretrained(out)
    return out


# small SAM dimensions (the real ViT-B is 768 wide, 12 deep, 1024 px, prompt dim 256)
TINY_SAM = SamArch(encoder_embed_dim=32, encoder_depth=2, encoder_num_heads=2, encoder_global_attn_indexes=(1,),
                   image_size=128, prompt_embed_dim=32, window_size=4, decoder_mlp_dim=64, decoder_num_heads=2,
                   iou_head_hidden_dim=32)


def make_tiny_sam(checkpoint: str | Path, arch: SamArch = TINY_SAM, *, seed: int = 0) -> Path:
    """A random-weight SAM saved as ``torch.save(model.state_dict(), checkpoint)`` (the layout of
    sam_vit_h_4b8939.pth) plus the sidecar ``<checkpoint stem>.json`` that tells the loader its
    dimensions (real checkpoints need none: their type is read from the weights)."""
    import torch

    from splatscan.detect.loading import build_sam

    checkpoint = Path(checkpoint)
    checkpoint.parent.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    sam = build_sam(arch)
    with torch.no_grad():  # predicted IoUs near 0.7 (random heads give values far outside [0, 1])
        last = sam.mask_decoder.iou_prediction_head.layers[-1]
        last.weight.normal_(0.0, 0.02)
        last.bias.fill_(0.7)
    torch.save(sam.state_dict(), checkpoint)
    doc = {"format": SAM_CONFIG_FORMAT, **asdict(arch)}
    checkpoint.with_suffix(".json").write_text(json.dumps(doc, indent=1))
    return checkpoint


def blob_image(width: int, height: int, seed: int) -> np.ndarray:
    """uint8 [height, width, 3]: a colour gradient with a few random discs (structured enough
    for random-weight models to vary over it)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:height, 0:width]
    img = np.stack([xx / width, yy / height, np.full((height, width), 0.5)], -1) * 120
    for _ in range(4):
        cx, cy, r = rng.uniform(0, width), rng.uniform(0, height), rng.uniform(8, 24) * max(width, height) / 96
        img[(xx - cx) ** 2 + (yy - cy) ** 2 < r * r] = rng.uniform(0, 255, 3)
    return img.clip(0, 255).astype(np.uint8)


def make_tiny_scan(root: str | Path, views: list[tuple[str, int, int]], classes: list[str], *,
                   extra: dict | None = None):
    """A scan directory with ``views`` = [(name, width, height)] blob images and pinhole cameras
    (identity rotation, one metre apart): enough for the detection stage."""
    from PIL import Image

    from splatscan.scene.cameras import Camera
    from splatscan.scene.scandir import ScanDir

    root = Path(root)
    scan = ScanDir.create(root, root.name, classes, extra=extra)
    (root / "images").mkdir(exist_ok=True)
    cams = []
    for i, (name, w, h) in enumerate(views):
        cams.append(Camera(name, w, h, 0.8 * w, 0.8 * w, w / 2, h / 2, np.eye(3), np.array([0.0, 0.0, float(i)]),
                           f"{name}.png"))
        Image.fromarray(blob_image(w, h, i)).save(root / "images" / f"{name}.png")
    scan.write_cameras(cams)
    return ScanDir(root)
