"""Type stubs of the native module (rust/python/src). Keep in step with the Rust signatures;
tests/test_stubs.py checks that every public name here exists and the other way round."""

from collections.abc import Sequence
from os import PathLike
from typing import Literal, TypedDict

import numpy as np
import numpy.typing as npt

__version__: str
DEFAULT_RESOLUTION: int

class MetahandlesError(Exception): ...
class MeshError(MetahandlesError): ...
class SolveError(MetahandlesError): ...
class ModelError(MetahandlesError): ...

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

class PrepareReport(TypedDict):
    file_vertices: int
    welded: int
    polygons: int
    triangles: int
    degenerate_dropped: int
    duplicates_dropped: int  # repeats of an earlier triangle (same corners, same turning order)
    loose_vertices: int

class PreparedMesh(TypedDict):
    vertices: FloatArray  # (n, 3), normalized into the unit sphere
    faces: IntArray  # (f, 3)
    vertex_map: IntArray  # (file vertices,): file vertex -> row of `vertices`
    center: list[float]  # normalized = (x - center) / scale
    scale: float
    report: PrepareReport

class SurfaceSample(TypedDict):
    points: FloatArray  # (p, 3)
    faces: IntArray  # (p,)
    barycentric: FloatArray  # (p, 3)

class LatticeReport(TypedDict):
    resolution: int
    grid_cells: int  # cells of the whole grid over the bounding box
    cells: int  # cells kept: touching the surface or inside it
    nodes: int
    tets: int
    bridges: int

class Weights(TypedDict):
    control_points: IntArray  # (c,) vertex indices
    control_positions: FloatArray  # (c, 3): C0, with W @ C0 == vertices (lattice, tet)
    weights: FloatArray  # (n, c)
    points: FloatArray  # (p, 3)
    point_weights: FloatArray  # (p, c)
    lattice: LatticeReport | None

def load_mesh(path: str | PathLike[str]) -> PreparedMesh: ...
def prepare_mesh(positions: npt.ArrayLike, faces: npt.ArrayLike | Sequence[Sequence[int]]) -> PreparedMesh: ...
def read_tet_mesh(path: str | PathLike[str]) -> tuple[FloatArray, IntArray]: ...
def write_tet_mesh(path: str | PathLike[str], vertices: npt.ArrayLike, tets: npt.ArrayLike) -> None: ...
def floor_rows(vertices: npt.ArrayLike) -> IntArray: ...  # vertices within 1 % of the height above the lowest (Z up)
def control_points(vertices: npt.ArrayLike, faces: npt.ArrayLike, count: int) -> IntArray: ...
def biharmonic_coordinates(vertices: npt.ArrayLike, elements: npt.ArrayLike, handles: npt.ArrayLike) -> FloatArray: ...
def sample_surface(vertices: npt.ArrayLike, faces: npt.ArrayLike, count: int, seed: int = 0) -> SurfaceSample: ...
def compute_weights(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    *,
    method: Literal["lattice", "tet", "surface"] = "lattice",
    control_points: npt.ArrayLike | None = None,
    count: int = 50,
    resolution: int = ...,
    points: int = 4096,
    seed: int = 0,
    tet_vertices: npt.ArrayLike | None = None,
    tets: npt.ArrayLike | None = None,
    mirror_pairs: bool = False,  # control points in mirror pairs about X = 0 (see Model.mirror_pairs)
) -> Weights: ...

def rigid_part_offsets(vertices: npt.ArrayLike, faces: npt.ArrayLike, offsets: npt.ArrayLike) -> FloatArray:
    """Offsets (k, n, 3), one field per handle over the mesh's vertices, with each edge-connected
    part's field replaced by its least-squares affine part ("keep parts rigid"): straight parts
    stay straight, and the result is linear in the offsets, so shape keys stay exact."""

class DragStartReport(TypedDict):
    floor_vertices: IntArray  # floor contacts some slider moves up or down
    floor_heights: FloatArray  # their heights (Z) at the drag's start
    diagonal: float  # the shape's bounding-box diagonal, the length pull measures in

class PullReport(TypedDict):
    values: FloatArray  # (k,) within the hard limits
    past_soft: npt.NDArray[np.bool_]  # (k,) past the plausible range
    distances: FloatArray  # (t,) each vertex's distance to its target afterwards
    floor_contacts: int

def drag_start(
    basis: npt.ArrayLike, offsets: npt.ArrayLike, ranges: npt.ArrayLike, values: npt.ArrayLike
) -> DragStartReport: ...
def pull(
    basis: npt.ArrayLike,  # (n, 3) undeformed positions
    offsets: npt.ArrayLike,  # (k, n, 3) per unit value of each slider
    ranges: npt.ArrayLike,  # (k, 2) plausible ranges; hard limits as the sliders'
    values: npt.ArrayLike,  # (k,) the current values
    vertices: npt.ArrayLike,  # (t,) vertex indices
    targets: npt.ArrayLike,  # (t, 3) where they should go
    weights: npt.ArrayLike | None = None,  # (t,) or (t, 3); default 1
    *,
    start: DragStartReport | None = None,  # default: drag_start at values
) -> PullReport:
    """Slider values within the hard limits that bring the vertices closest to their targets,
    near the current values, inside the plausible ranges unless the targets need more; the
    floor contacts keep their height. Only the rows of the pulled vertices are read."""

class Model:
    """MetaHandleNet + DeformNet, eval mode. ``handles`` are (m, c, 3), each of unit norm;
    ``ranges`` (m, 2) hold L and R per handle; coefficients a move control points by
    sum_j a_j handles[j]."""

    @property
    def metadata(self) -> dict[str, str | int]: ...
    @property
    def mirror_pairs(self) -> bool: ...  # mirror-symmetric handles: compute weights with mirror_pairs=True
    @property
    def keeps_floor(self) -> bool: ...
    @property
    def sliders(self) -> list[bool]: ...  # per handle: gets a slider (not named "unused")  # handles keep the floor contacts (pass floor_weights)
    def predict_handles(
        self,
        points: npt.ArrayLike,
        point_weights: npt.ArrayLike,
        control_positions: npt.ArrayLike,
        floor_weights: npt.ArrayLike | None = None,  # weight rows of the mesh's floor_rows
    ) -> dict[str, FloatArray]: ...  # handles, ranges
    def fit(
        self,
        points: npt.ArrayLike,
        point_weights: npt.ArrayLike,
        control_positions: npt.ArrayLike,
        target_points: npt.ArrayLike,
        floor_weights: npt.ArrayLike | None = None,
    ) -> dict[str, FloatArray | float]: ...  # coefficients, global_coefficients, distance_before, distance_after, handles, ranges, deformed_controls, deformed_points
    def predict_fit(
        self,
        points: npt.ArrayLike,
        point_weights: npt.ArrayLike,
        control_positions: npt.ArrayLike,
        target_points: npt.ArrayLike,
        floor_weights: npt.ArrayLike | None = None,
    ) -> dict[str, FloatArray | float]: ...  # DeformNet's one pass, same keys as fit
    def save(self, path: str | PathLike[str], metadata: dict[str, str] | None = None) -> None: ...
    @property
    def has_shape_prior(self) -> bool: ...

def load_model(path: str | PathLike[str]) -> Model: ...  # a shipped model's name, or a path
def shipped_models() -> list[str]: ...
def model_metadata(path: str | PathLike[str]) -> dict[str, str | int]: ...  # from the header alone
def global_handles(
    points: npt.ArrayLike, control_positions: npt.ArrayLike
) -> dict[str, FloatArray | list[str]]: ...  # handles (4, c, 3), ranges (4, 2), names
def init_model(
    seed: int = 0, control_points: int = 50, handles: int = 15, points: int = 4096, category: str = "untrained"
) -> Model: ...
def import_checkpoint(path: str | PathLike[str], control_points: int = 50, category: str = "chair") -> Model: ...

class FrameReport(TypedDict):
    up: str  # "x", "-x", "y", "-y", "z" or "-z": the file axis that points up
    front: str  # the file axis the front faces
    rotation: FloatArray  # (3, 3): model = rotation @ file (models: Z up, front -Y)
    method: str  # "given", "prior" (the model's shape prior) or "heuristics"
    distance: float | None  # to the nearest training shape, in the chosen frame
    category_score: float | None  # small for the model's category
    looks_like_category: bool | None  # None without a calibrated prior
    category: str | None
    description: str

def frame_rotation(up: str, front: str) -> FloatArray: ...
def detect_frame(
    positions: npt.ArrayLike,
    triangles: npt.ArrayLike,
    up: str = "auto",
    front: str = "auto",
    model: Model | None = None,
) -> FrameReport: ...
