"""Image quality metrics on torch tensors: PSNR and SSIM (pytorch_msssim's 11x11 Gaussian
window, sigma 1.5, as in the 3DGS papers)."""

from __future__ import annotations


def to_nchw(img):
    """[H, W, 3] -> [1, 3, H, W]."""
    return img.permute(2, 0, 1)[None]


def psnr(pred, target) -> float:
    """PSNR in dB of two [H, W, 3] tensors in 0..1."""
    import torch

    mse = torch.mean((pred.clamp(0, 1) - target) ** 2).item()
    return float("inf") if mse == 0 else float(-10.0 * torch.log10(torch.tensor(mse)).item())


def ssim(pred, target):
    """SSIM of two [H, W, 3] tensors in 0..1 (differentiable; a 0-dim tensor). Images smaller
    than the 11-pixel window use a smaller odd window."""
    from pytorch_msssim import ssim as _ssim

    win = min(11, min(pred.shape[0], pred.shape[1]) // 2 * 2 - 1)
    return _ssim(to_nchw(pred), to_nchw(target), data_range=1.0, size_average=True, win_size=max(win, 3))
