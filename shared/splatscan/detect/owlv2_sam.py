"""The paper's 2D detector (§3.1): OWLv2 open-vocabulary boxes, SAM masks prompted by them.

Per view: OWLv2 scores every patch box against the class prompts (the top class per box, as
OWLv2's post-processing does); boxes are mapped from OWLv2's padded square to the view's pixel
frame, thresholded per class, de-duplicated by per-class NMS and capped; SAM embeds the view
once (SamPredictor's resize and normalisation, batched over views) and decodes all its boxes
in one batch, keeping per box the mask with the best predicted IoU. A mask's confidence is the
OWLv2 score times SAM's predicted IoU (clipped to [0, 1]).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatscan.detect.classes import ClassSpec
from splatscan.errors import InputError
from splatscan.scene.masks import MaskRecord, ViewMasks


@dataclass(frozen=True)
class Owlv2SamConfig:
    """Post-processing knobs. The paper gives no values; these are OWL-ViT's usual ones."""

    nms_iou: float = 0.3  # per-class NMS IoU
    min_confidence: float = 0.1  # masks with score x IoU below this are dropped
    max_boxes: int = 100  # per view, highest scores first (bounds SAM's batch)
    min_box_px: float = 1.0  # boxes thinner than this after clipping to the view are dropped


@dataclass
class Boxes:
    """One view's OWLv2 detections in the view's pixel frame."""

    xyxy: np.ndarray  # [N, 4] float32, x0 y0 x1 y1 in pixels
    scores: np.ndarray  # [N] float32, OWLv2 sigmoid scores
    labels: np.ndarray  # [N] int64, index into the detector's classes


class Owlv2SamDetector:
    """``Detector`` over an OWLv2 processor + model and a SAM model (already loaded)."""

    name = "owlv2-sam"

    def __init__(self, processor, owlv2, sam, classes: list[ClassSpec], config: Owlv2SamConfig = Owlv2SamConfig()):
        from segment_anything.utils.transforms import ResizeLongestSide

        if not classes:
            raise InputError("no classes to detect: the class list is empty")
        self.processor, self.owlv2, self.sam = processor, owlv2, sam
        self.classes = list(classes)
        self.config = config
        self.transform = ResizeLongestSide(sam.image_encoder.img_size)  # SamPredictor's resize
        self.thresholds = np.array([c.threshold for c in self.classes], np.float32)  # [C]
        self._check_prompts()

    @classmethod
    def from_files(cls, owlv2_dir: str | Path, sam_checkpoint: str | Path, classes: list[ClassSpec], *,
                   sam_type: str = "auto", device: str = "cpu",
                   config: Owlv2SamConfig = Owlv2SamConfig()) -> Owlv2SamDetector:
        from splatscan.detect.loading import load_owlv2, load_sam

        processor, owlv2 = load_owlv2(owlv2_dir, device)
        sam = load_sam(sam_checkpoint, sam_type, device)
        return cls(processor, owlv2, sam, classes, config)

    @property
    def device(self):
        return next(self.owlv2.parameters()).device

    def _check_prompts(self) -> None:
        """Every prompt must fit OWLv2's text encoder whole (truncation would change the query)."""
        limit = int(self.owlv2.config.text_config.max_position_embeddings)
        tok = self.processor.tokenizer
        for spec in self.classes:
            n = len(tok(spec.prompt)["input_ids"])
            if n > limit:
                raise InputError(f"class '{spec.name}': its prompt '{spec.prompt}' is {n} tokens, OWLv2's text "
                                 f"encoder takes at most {limit} (start and end tokens included); shorten it "
                                 "or give the class a shorter 'prompt' in the class file")

    # -- OWLv2 --------------------------------------------------------------------------------
    def boxes(self, images: list[np.ndarray]) -> list[Boxes]:
        """OWLv2 detections of a batch of uint8 [H, W, 3] images, after thresholds and NMS."""
        import torch
        from torchvision.ops import batched_nms

        prompts = [c.prompt for c in self.classes]
        inputs = self.processor(text=[prompts] * len(images), images=images, return_tensors="pt",
                                padding="max_length", truncation=True).to(self.device)
        with torch.no_grad():
            out = self.owlv2(**inputs)
        # target_sizes=None: boxes stay normalised to the padded square (OWLv2 pads bottom/right
        # to max(H, W) before resizing), so max(H, W) maps them to the view's pixels.
        results = self.processor.post_process_grounded_object_detection(
            out, threshold=float(self.thresholds.min()), target_sizes=None)
        thr = torch.as_tensor(self.thresholds, device=self.device)
        found = []
        for img, res in zip(images, results, strict=False):
            h, w = img.shape[:2]
            xyxy = res["boxes"].float() * float(max(h, w))
            xyxy[:, 0::2] = xyxy[:, 0::2].clamp(0, w)
            xyxy[:, 1::2] = xyxy[:, 1::2].clamp(0, h)
            scores, labels = res["scores"].float(), res["labels"].long()
            keep = ((scores > thr[labels]) & (xyxy[:, 2] - xyxy[:, 0] >= self.config.min_box_px)
                    & (xyxy[:, 3] - xyxy[:, 1] >= self.config.min_box_px))
            xyxy, scores, labels = xyxy[keep], scores[keep], labels[keep]
            keep = batched_nms(xyxy, scores, labels, self.config.nms_iou)[: self.config.max_boxes]
            found.append(Boxes(xyxy[keep].cpu().numpy(), scores[keep].cpu().numpy(), labels[keep].cpu().numpy()))
        return found

    # -- SAM ------------------------------------------------------------------------------------
    def embed(self, images: list[np.ndarray]):
        """SAM image embeddings of a batch, one per view: ([B, C, h, w] tensor, input sizes)."""
        import torch

        tf = self.transform
        batch, sizes = [], []
        for img in images:
            x = torch.as_tensor(tf.apply_image(img), device=self.device).permute(2, 0, 1)[None]
            sizes.append(tuple(x.shape[-2:]))
            batch.append(self.sam.preprocess(x))
        with torch.no_grad():
            return self.sam.image_encoder(torch.cat(batch)), sizes

    def masks(self, features, input_size: tuple[int, int], image_size: tuple[int, int], xyxy: np.ndarray):
        """Best SAM mask per box: (bool [N, H, W] numpy, predicted IoU [N]). ``features`` [1, C, h, w].

        What ``SamPredictor.predict_torch(boxes=..., multimask_output=True)`` computes, except
        that only the best of the three candidates is upsampled to the view (a third of the
        upsampling time and memory)."""
        import torch

        if len(xyxy) == 0:
            return np.zeros((0, *image_size), bool), np.zeros(0, np.float32)
        sam = self.sam
        boxes = self.transform.apply_boxes_torch(torch.as_tensor(xyxy, device=self.device), image_size)
        with torch.no_grad():
            sparse, dense = sam.prompt_encoder(points=None, boxes=boxes, masks=None)
            low_res, iou = sam.mask_decoder(image_embeddings=features, image_pe=sam.prompt_encoder.get_dense_pe(),
                                            sparse_prompt_embeddings=sparse, dense_prompt_embeddings=dense,
                                            multimask_output=True)  # [N, 3, 256, 256], [N, 3]
            best = iou.argmax(dim=1)
            rows = torch.arange(len(best), device=best.device)
            masks = sam.postprocess_masks(low_res[rows, best][:, None], input_size, image_size)[:, 0]
            return (masks > sam.mask_threshold).cpu().numpy(), iou[rows, best].float().cpu().numpy()

    # -- the Detector protocol ------------------------------------------------------------------
    def detect_batch(self, views: list[str], images: list[np.ndarray],
                     classes: list[str] | None = None) -> list[ViewMasks]:
        """Masks of several views (one OWLv2 forward and one SAM image-encoder pass for all)."""
        wanted = self._wanted(classes)
        boxes = self.boxes(images)
        features, sizes = self.embed(images)
        out = []
        for i, (view, img, det) in enumerate(zip(views, images, boxes, strict=False)):
            h, w = img.shape[:2]
            sel = np.isin(det.labels, wanted)
            det = Boxes(det.xyxy[sel], det.scores[sel], det.labels[sel])
            masks, iou = self.masks(features[i:i + 1], sizes[i], (h, w), det.xyxy)
            conf = det.scores * np.clip(iou, 0.0, 1.0)  # [N]
            records: list[MaskRecord] = []
            for j in np.argsort(-conf, kind="stable"):
                if conf[j] < self.config.min_confidence:
                    continue
                mask = masks[j]
                if not mask.any():  # SAM can return an empty mask for a sliver box
                    continue
                x0, y0, x1, y1 = (float(v) for v in det.xyxy[j])
                rec = MaskRecord.from_mask(len(records) + 1, self.classes[det.labels[j]].name, mask, float(conf[j]))
                rec.extra = {"box": [round(x0, 2), round(y0, 2), round(x1 - x0, 2), round(y1 - y0, 2)],
                             "detector_score": float(det.scores[j]), "mask_iou": float(iou[j])}
                records.append(rec)
            out.append(ViewMasks(view, w, h, records))
        return out

    def detect(self, view: str, image: np.ndarray | None, classes: list[str]) -> ViewMasks:
        if image is None:
            raise InputError(f"view '{view}': the owlv2-sam detector needs the view's image")
        return self.detect_batch([view], [image], classes)[0]

    def _wanted(self, classes: list[str] | None) -> np.ndarray:
        names = [c.name for c in self.classes]
        if classes is None:
            return np.arange(len(names))
        unknown = [c for c in classes if c not in names]
        if unknown:
            raise InputError(f"class '{unknown[0]}' is not among the detector's classes {names}")
        return np.array([names.index(c) for c in classes], np.int64)
