"""Glass / mirror segmentation data sets in their folder layouts (GDD, MSD, EBLNet's copies).

A data set folder holds RGB images and 0/255 masks matched by file stem, in one of the layouts:

* ``ROOT/[SPLIT/]image/NAME.jpg`` + ``ROOT/[SPLIT/]mask/NAME.png`` (GDD, MSD; also ``images`` /
  ``masks``, ``imgs`` / ``gt``);
* ``ROOT/NAME.jpg`` + ``ROOT/NAME.png`` side by side (a flat folder).

Decoding and resizing use Pillow (the ``torch`` or ``onnx`` extra). The torch ``Dataset`` here
resizes to a square training size (bilinear images, nearest-neighbour masks) and applies the
augmentations of GDNet / EBLNet training: a horizontal flip and a Gaussian blur, each with
probability ½.
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FormatError, InputError, SourceError

__all__ = [
    "Pair",
    "SegFolder",
    "check_rgb",
    "find_pairs",
    "read_image",
    "read_mask",
    "resize_mask",
    "resize_prob",
    "resize_rgb",
    "to_input",
]

IMAGE_DIRS = ("image", "images", "imgs", "img")
MASK_DIRS = ("mask", "masks", "gt", "masks_png")
IMAGE_EXT = (".jpg", ".jpeg", ".png", ".bmp")
MASK_EXT = (".png", ".bmp")
#: The largest image accepted (pixels); larger files are refused before decoding.
MAX_PIXELS = 64_000_000


@dataclass(frozen=True)
class Pair:
    name: str
    image: Path
    mask: Path


def _pil() -> Any:
    try:
        from PIL import Image
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError("glassrs.seg needs Pillow to read images: pip install 'glassrs[torch]'") from e
    return Image


def _open(path: Path, what: str) -> Any:
    Image = _pil()
    try:
        im = Image.open(path)
        w, h = im.size
        if w * h > MAX_PIXELS:
            raise FormatError(f"{what}: {path} is {w}×{h} pixels, more than {MAX_PIXELS}")
        im.load()
        return im
    except FormatError:
        raise
    except FileNotFoundError as e:
        raise SourceError(f"{what}: no such file: {path}") from e
    except (OSError, ValueError, Image.DecompressionBombError) as e:
        raise FormatError(f"{what}: {path} is not a readable image: {e}") from e


def read_image(path: str | Path) -> np.ndarray:
    """RGB uint8 (H, W, 3) of an image file."""
    return np.asarray(_open(Path(path), "image").convert("RGB"))


def read_mask(path: str | Path) -> np.ndarray:
    """Bool (H, W) of a mask file (grey level >= 128 is glass)."""
    return np.asarray(_open(Path(path), "mask").convert("L")) >= 128


def _files(d: Path, exts: Sequence[str]) -> dict[str, Path]:
    return {p.stem: p for p in sorted(d.iterdir()) if p.is_file() and p.suffix.lower() in exts}


def find_pairs(root: str | Path, split: str | None = None) -> list[Pair]:
    """Image / mask pairs of a data set folder (sorted by name); ``split`` e.g. ``"train"``."""
    base = Path(root)
    if split:
        base = base / split
    if not base.is_dir():
        raise SourceError(f"data: no such folder: {base}")
    img_dir = next((base / d for d in IMAGE_DIRS if (base / d).is_dir()), None)
    mask_dir = next((base / d for d in MASK_DIRS if (base / d).is_dir()), None)
    if img_dir is not None and mask_dir is not None:
        images, masks = _files(img_dir, IMAGE_EXT), _files(mask_dir, MASK_EXT)
    else:
        # flat: NAME.jpg beside NAME.png
        images = _files(base, (".jpg", ".jpeg"))
        masks = _files(base, MASK_EXT)
    pairs = [Pair(n, images[n], masks[n]) for n in sorted(images) if n in masks]
    if not pairs:
        raise SourceError(
            f"data: no image/mask pairs in {base} "
            "(expected image/ + mask/ folders, or NAME.jpg beside NAME.png)"
        )
    return pairs


def check_rgb(rgb: Any, name: str = "rgb") -> np.ndarray:
    """The image as a (H, W, 3) uint8 array, or an :class:`~glassrs.InputError` naming ``name``."""
    a = np.asarray(rgb)
    if a.dtype != np.uint8:
        raise InputError(f"{name}: expected uint8, got dtype {a.dtype}")
    if a.ndim != 3 or a.shape[2] != 3:
        raise InputError(f"{name}: expected shape (H, W, 3), got {a.shape}")
    if a.shape[0] < 8 or a.shape[1] < 8:
        raise InputError(f"{name}: expected at least 8×8 pixels, got {a.shape[:2]}")
    return a


def to_input(rgb: np.ndarray) -> np.ndarray:
    """(1, 3, H, W) float32 in [0, 1] of a checked (H, W, 3) uint8 image."""
    return np.ascontiguousarray(rgb.transpose(2, 0, 1)[None], dtype=np.float32) / np.float32(255.0)


def resize_rgb(rgb: np.ndarray, size: int) -> np.ndarray:
    """An RGB uint8 image resized to ``size``×``size`` as the training data is (Pillow bilinear)."""
    Image = _pil()
    if rgb.shape[0] == size and rgb.shape[1] == size:
        return rgb
    return np.asarray(Image.fromarray(rgb).resize((size, size), Image.Resampling.BILINEAR))


def resize_prob(prob: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """A float32 (h, w) probability map resized (bilinear) to ``shape`` = (H, W), clipped to [0, 1]."""
    Image = _pil()
    p = np.ascontiguousarray(prob, dtype=np.float32)
    if p.shape != tuple(shape):
        p = np.asarray(Image.fromarray(p).resize((shape[1], shape[0]), Image.Resampling.BILINEAR))
    return np.clip(p, 0.0, 1.0).astype(np.float32, copy=False)


def resize_mask(mask: np.ndarray, size: int) -> np.ndarray:
    """A bool mask resized (nearest neighbour) to ``size``×``size``."""
    Image = _pil()
    m = Image.fromarray(mask.astype(np.uint8) * 255)
    return np.asarray(m.resize((size, size), Image.Resampling.NEAREST)) >= 128


class SegFolder:
    """A torch ``Dataset`` of (image float (3, S, S) in [0, 1], mask float (S, S) 0/1) pairs.

    ``size``: the square training size (416 in the papers); ``train`` turns the flip and blur
    augmentations on; ``cache`` keeps the resized pairs in memory (of the process that reads them:
    with loader workers, of each worker for one epoch).
    """

    def __init__(
        self,
        pairs: Sequence[Pair],
        size: int = 416,
        train: bool = True,
        flip: bool = True,
        blur: bool = True,
        cache: bool = False,
        seed: int | None = None,
    ):
        if size < 16:
            raise InputError(f"size: expected at least 16 pixels, got {size}")
        if not pairs:
            raise InputError("pairs: expected at least one image/mask pair")
        self.pairs = list(pairs)
        self.size = int(size)
        self.train = train
        self.flip = flip and train
        self.blur = blur and train
        self._cache: dict[int, tuple[Any, Any]] | None = {} if cache else None
        self._rng = random.Random(seed)

    def __len__(self) -> int:
        return len(self.pairs)

    def _load(self, i: int) -> tuple[Any, Any]:
        if self._cache is not None and i in self._cache:
            return self._cache[i]
        Image = _pil()
        p = self.pairs[i]
        img = _open(p.image, "image").convert("RGB")
        mask = _open(p.mask, "mask").convert("L")
        if img.size != mask.size:
            raise FormatError(f"data: {p.image.name} is {img.size} pixels but its mask {mask.size}")
        s = (self.size, self.size)
        img = img.resize(s, Image.Resampling.BILINEAR)
        mask = mask.resize(s, Image.Resampling.NEAREST)
        if self._cache is not None:
            self._cache[i] = (img, mask)
        return img, mask

    def __getitem__(self, key: int | tuple[int, int]) -> tuple[Any, Any]:
        """Pair ``key``; a key ``(index, seed)`` draws the augmentation from ``seed`` (the training
        loop does this, so that loader workers and resumed runs augment alike)."""
        import torch
        from PIL import Image, ImageFilter

        if isinstance(key, tuple):
            i, rng = int(key[0]), random.Random(int(key[1]))
        else:
            i, rng = int(key), self._rng
        img, mask = self._load(i)
        if self.flip and rng.random() < 0.5:
            img = img.transpose(Image.Transpose.FLIP_LEFT_RIGHT)
            mask = mask.transpose(Image.Transpose.FLIP_LEFT_RIGHT)
        if self.blur and rng.random() < 0.5:
            img = img.filter(ImageFilter.GaussianBlur(radius=0.15 + 1.15 * rng.random()))
        x = torch.from_numpy(np.asarray(img, dtype=np.float32) / 255.0).permute(2, 0, 1).contiguous()
        m = torch.from_numpy((np.asarray(mask) >= 128).astype(np.float32))
        return x, m
