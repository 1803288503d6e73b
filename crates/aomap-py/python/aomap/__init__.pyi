# Generated from the settings schema by `python -m aomap._stubgen`; do not edit.
import os
from typing import Any, Callable, Dict, List, Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, os.PathLike[str]]

class DecodeError(OSError): ...
class InternalError(RuntimeError): ...

class Settings:
    method: Literal['differential', 'horizon', 'raytrace', 'combined']
    step: float
    strength: float
    wrap: Literal['repeat', 'clamp', 'auto']
    convention: Literal['opengl', 'directx', 'auto']
    radius: float
    directions: int
    rays: int
    height_scale: float
    min_nz: float
    mix: float
    height_map: Union[str, os.PathLike[str], npt.ArrayLike]
    height_depth: str
    black: float
    white: float
    gamma: float
    invert: bool
    fill: float
    bits: Literal[8, 16]
    compression: Literal['fast', 'default', 'best']
    suffix: str
    max_pixels: int
    dds_format: Literal['bc4', 'r8', 'r16', 'auto']
    pack_channel: Literal['r', 'g', 'b', 'a']
    def __init__(
        self,
        *,
        method: Literal['differential', 'horizon', 'raytrace', 'combined'] = 'combined',
        step: float = 1.0,
        strength: float = 1.0,
        wrap: Literal['repeat', 'clamp', 'auto'] = 'repeat',
        convention: Literal['opengl', 'directx', 'auto'] = 'auto',
        radius: float = 32.0,
        directions: int = 16,
        rays: int = 256,
        height_scale: float = 1.0,
        min_nz: float = 0.05,
        mix: float = 0.5,
        height_map: Union[str, os.PathLike[str], npt.ArrayLike] = 'auto',
        height_depth: str = 'auto',
        black: float = 0.0,
        white: float = 1.0,
        gamma: float = 1.0,
        invert: bool = False,
        fill: float = 1.0,
        bits: Literal[8, 16] = 8,
        compression: Literal['fast', 'default', 'best'] = 'fast',
        suffix: str = '_ao',
        max_pixels: int = 1073741824,
        dds_format: Literal['bc4', 'r8', 'r16', 'auto'] = 'auto',
        pack_channel: Literal['r', 'g', 'b', 'a'] = 'r',
    ) -> None: ...
    @staticmethod
    def from_toml(text: str) -> Settings: ...
    @staticmethod
    def load(path: _Path) -> Settings: ...
    def to_toml(self) -> str: ...
    def save(self, path: _Path, overwrite: bool = False) -> None: ...
    def replace(self, **keywords: Any) -> Settings: ...
    def to_dict(self) -> Dict[str, Any]: ...

def specs() -> List[Dict[str, Any]]: ...
def output_name(input: _Path, suffix: str = "_ao", ext: str = "png") -> str: ...
def write_ao(
    ao: npt.ArrayLike,
    path: _Path,
    *,
    overwrite: bool = False,
    settings: Optional[Settings] = None,
    method: Literal['differential', 'horizon', 'raytrace', 'combined'] = 'combined',
    step: float = 1.0,
    strength: float = 1.0,
    wrap: Literal['repeat', 'clamp', 'auto'] = 'repeat',
    convention: Literal['opengl', 'directx', 'auto'] = 'auto',
    radius: float = 32.0,
    directions: int = 16,
    rays: int = 256,
    height_scale: float = 1.0,
    min_nz: float = 0.05,
    mix: float = 0.5,
    height_map: Union[str, os.PathLike[str], npt.ArrayLike] = 'auto',
    height_depth: str = 'auto',
    black: float = 0.0,
    white: float = 1.0,
    gamma: float = 1.0,
    invert: bool = False,
    fill: float = 1.0,
    bits: Literal[8, 16] = 8,
    compression: Literal['fast', 'default', 'best'] = 'fast',
    suffix: str = '_ao',
    max_pixels: int = 1073741824,
    dds_format: Literal['bc4', 'r8', 'r16', 'auto'] = 'auto',
    pack_channel: Literal['r', 'g', 'b', 'a'] = 'r',
) -> None: ...
def bake(
    normals: npt.ArrayLike,
    settings: Optional[Settings] = None,
    *,
    mask: Optional[npt.ArrayLike] = None,
    progress: Optional[Callable[[str, Optional[float]], Any]] = None,
    method: Literal['differential', 'horizon', 'raytrace', 'combined'] = 'combined',
    step: float = 1.0,
    strength: float = 1.0,
    wrap: Literal['repeat', 'clamp', 'auto'] = 'repeat',
    convention: Literal['opengl', 'directx', 'auto'] = 'auto',
    radius: float = 32.0,
    directions: int = 16,
    rays: int = 256,
    height_scale: float = 1.0,
    min_nz: float = 0.05,
    mix: float = 0.5,
    height_map: Union[str, os.PathLike[str], npt.ArrayLike] = 'auto',
    height_depth: str = 'auto',
    black: float = 0.0,
    white: float = 1.0,
    gamma: float = 1.0,
    invert: bool = False,
    fill: float = 1.0,
    bits: Literal[8, 16] = 8,
    compression: Literal['fast', 'default', 'best'] = 'fast',
    suffix: str = '_ao',
    max_pixels: int = 1073741824,
    dds_format: Literal['bc4', 'r8', 'r16', 'auto'] = 'auto',
    pack_channel: Literal['r', 'g', 'b', 'a'] = 'r',
) -> npt.NDArray[np.float32]: ...
def height(
    normals: npt.ArrayLike,
    settings: Optional[Settings] = None,
    *,
    method: Literal['differential', 'horizon', 'raytrace', 'combined'] = 'combined',
    step: float = 1.0,
    strength: float = 1.0,
    wrap: Literal['repeat', 'clamp', 'auto'] = 'repeat',
    convention: Literal['opengl', 'directx', 'auto'] = 'auto',
    radius: float = 32.0,
    directions: int = 16,
    rays: int = 256,
    height_scale: float = 1.0,
    min_nz: float = 0.05,
    mix: float = 0.5,
    height_map: Union[str, os.PathLike[str], npt.ArrayLike] = 'auto',
    height_depth: str = 'auto',
    black: float = 0.0,
    white: float = 1.0,
    gamma: float = 1.0,
    invert: bool = False,
    fill: float = 1.0,
    bits: Literal[8, 16] = 8,
    compression: Literal['fast', 'default', 'best'] = 'fast',
    suffix: str = '_ao',
    max_pixels: int = 1073741824,
    dds_format: Literal['bc4', 'r8', 'r16', 'auto'] = 'auto',
    pack_channel: Literal['r', 'g', 'b', 'a'] = 'r',
) -> npt.NDArray[np.float32]: ...
def bent_normals(
    normals: npt.ArrayLike,
    settings: Optional[Settings] = None,
    *,
    method: Literal['differential', 'horizon', 'raytrace', 'combined'] = 'combined',
    step: float = 1.0,
    strength: float = 1.0,
    wrap: Literal['repeat', 'clamp', 'auto'] = 'repeat',
    convention: Literal['opengl', 'directx', 'auto'] = 'auto',
    radius: float = 32.0,
    directions: int = 16,
    rays: int = 256,
    height_scale: float = 1.0,
    min_nz: float = 0.05,
    mix: float = 0.5,
    height_map: Union[str, os.PathLike[str], npt.ArrayLike] = 'auto',
    height_depth: str = 'auto',
    black: float = 0.0,
    white: float = 1.0,
    gamma: float = 1.0,
    invert: bool = False,
    fill: float = 1.0,
    bits: Literal[8, 16] = 8,
    compression: Literal['fast', 'default', 'best'] = 'fast',
    suffix: str = '_ao',
    max_pixels: int = 1073741824,
    dds_format: Literal['bc4', 'r8', 'r16', 'auto'] = 'auto',
    pack_channel: Literal['r', 'g', 'b', 'a'] = 'r',
) -> npt.NDArray[np.float32]: ...
def decide(
    normals: npt.ArrayLike,
    settings: Optional[Settings] = None,
    *,
    method: Literal['differential', 'horizon', 'raytrace', 'combined'] = 'combined',
    step: float = 1.0,
    strength: float = 1.0,
    wrap: Literal['repeat', 'clamp', 'auto'] = 'repeat',
    convention: Literal['opengl', 'directx', 'auto'] = 'auto',
    radius: float = 32.0,
    directions: int = 16,
    rays: int = 256,
    height_scale: float = 1.0,
    min_nz: float = 0.05,
    mix: float = 0.5,
    height_map: Union[str, os.PathLike[str], npt.ArrayLike] = 'auto',
    height_depth: str = 'auto',
    black: float = 0.0,
    white: float = 1.0,
    gamma: float = 1.0,
    invert: bool = False,
    fill: float = 1.0,
    bits: Literal[8, 16] = 8,
    compression: Literal['fast', 'default', 'best'] = 'fast',
    suffix: str = '_ao',
    max_pixels: int = 1073741824,
    dds_format: Literal['bc4', 'r8', 'r16', 'auto'] = 'auto',
    pack_channel: Literal['r', 'g', 'b', 'a'] = 'r',
) -> Dict[str, Any]: ...
def bake_file(
    input: _Path,
    output: Optional[_Path] = None,
    *,
    overwrite: bool = False,
    height_out: Optional[_Path] = None,
    bent_normals_out: Optional[_Path] = None,
    pack_into: Optional[_Path] = None,
    mask: Optional[_Path] = None,
    progress: Optional[Callable[[str, Optional[float]], Any]] = None,
    settings: Optional[Settings] = None,
    method: Literal['differential', 'horizon', 'raytrace', 'combined'] = 'combined',
    step: float = 1.0,
    strength: float = 1.0,
    wrap: Literal['repeat', 'clamp', 'auto'] = 'repeat',
    convention: Literal['opengl', 'directx', 'auto'] = 'auto',
    radius: float = 32.0,
    directions: int = 16,
    rays: int = 256,
    height_scale: float = 1.0,
    min_nz: float = 0.05,
    mix: float = 0.5,
    height_map: Union[str, os.PathLike[str], npt.ArrayLike] = 'auto',
    height_depth: str = 'auto',
    black: float = 0.0,
    white: float = 1.0,
    gamma: float = 1.0,
    invert: bool = False,
    fill: float = 1.0,
    bits: Literal[8, 16] = 8,
    compression: Literal['fast', 'default', 'best'] = 'fast',
    suffix: str = '_ao',
    max_pixels: int = 1073741824,
    dds_format: Literal['bc4', 'r8', 'r16', 'auto'] = 'auto',
    pack_channel: Literal['r', 'g', 'b', 'a'] = 'r',
) -> Dict[str, Any]: ...
def height_file(
    input: _Path,
    output: Optional[_Path] = None,
    *,
    overwrite: bool = False,
    progress: Optional[Callable[[str, Optional[float]], Any]] = None,
    settings: Optional[Settings] = None,
    method: Literal['differential', 'horizon', 'raytrace', 'combined'] = 'combined',
    step: float = 1.0,
    strength: float = 1.0,
    wrap: Literal['repeat', 'clamp', 'auto'] = 'repeat',
    convention: Literal['opengl', 'directx', 'auto'] = 'auto',
    radius: float = 32.0,
    directions: int = 16,
    rays: int = 256,
    height_scale: float = 1.0,
    min_nz: float = 0.05,
    mix: float = 0.5,
    height_map: Union[str, os.PathLike[str], npt.ArrayLike] = 'auto',
    height_depth: str = 'auto',
    black: float = 0.0,
    white: float = 1.0,
    gamma: float = 1.0,
    invert: bool = False,
    fill: float = 1.0,
    bits: Literal[8, 16] = 8,
    compression: Literal['fast', 'default', 'best'] = 'fast',
    suffix: str = '_ao',
    max_pixels: int = 1073741824,
    dds_format: Literal['bc4', 'r8', 'r16', 'auto'] = 'auto',
    pack_channel: Literal['r', 'g', 'b', 'a'] = 'r',
) -> Dict[str, Any]: ...
def bake_files(
    inputs: Sequence[_Path],
    out_dir: Optional[_Path] = None,
    *,
    overwrite: bool = False,
    skip_existing: bool = False,
    height: bool = False,
    settings: Optional[Settings] = None,
    method: Literal['differential', 'horizon', 'raytrace', 'combined'] = 'combined',
    step: float = 1.0,
    strength: float = 1.0,
    wrap: Literal['repeat', 'clamp', 'auto'] = 'repeat',
    convention: Literal['opengl', 'directx', 'auto'] = 'auto',
    radius: float = 32.0,
    directions: int = 16,
    rays: int = 256,
    height_scale: float = 1.0,
    min_nz: float = 0.05,
    mix: float = 0.5,
    height_map: Union[str, os.PathLike[str], npt.ArrayLike] = 'auto',
    height_depth: str = 'auto',
    black: float = 0.0,
    white: float = 1.0,
    gamma: float = 1.0,
    invert: bool = False,
    fill: float = 1.0,
    bits: Literal[8, 16] = 8,
    compression: Literal['fast', 'default', 'best'] = 'fast',
    suffix: str = '_ao',
    max_pixels: int = 1073741824,
    dds_format: Literal['bc4', 'r8', 'r16', 'auto'] = 'auto',
    pack_channel: Literal['r', 'g', 'b', 'a'] = 'r',
) -> List[Dict[str, Any]]: ...
