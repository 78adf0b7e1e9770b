"""Type stub of the native module (PyO3); the documented API is :mod:`lbssd`."""

from typing import List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

_OperatorParts = Tuple[
    npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]
]

def read_mesh(path: str) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]: ...
def operators(v: np.ndarray, f: np.ndarray, unit_area: bool = True) -> Tuple[_OperatorParts, float]: ...
def spectrum(
    v: np.ndarray,
    f: np.ndarray,
    k: int = 300,
    threads: Optional[int] = None,
    shift: float = -0.01,
    operators: bool = False,
) -> Tuple[
    npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], float, Optional[_OperatorParts]
]: ...
def heat_geodesics(
    v: np.ndarray, f: np.ndarray, sources: np.ndarray, threads: Optional[int] = None
) -> npt.NDArray[np.float64]: ...
def hks(evals: np.ndarray, evecs: np.ndarray, count: int = 100) -> npt.NDArray[np.float32]: ...
def wks(evals: np.ndarray, evecs: np.ndarray, count: int = 100) -> npt.NDArray[np.float32]: ...
def match_codes(
    a: np.ndarray, b: np.ndarray, k: int = 1, threads: Optional[int] = None
) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.int32]]: ...
def correspond(
    v_a: np.ndarray,
    f_a: np.ndarray,
    v_b: np.ndarray,
    f_b: np.ndarray,
    model: Model,
    spectrum_a: Optional[Tuple[np.ndarray, np.ndarray]] = None,
    spectrum_b: Optional[Tuple[np.ndarray, np.ndarray]] = None,
    refine: bool = True,
    orientation: bool = True,
    k_start: int = 20,
    k_end: int = 120,
    step: int = 5,
    samples: int = 0,
    local_from: int = 90,
    threads: Optional[int] = None,
) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], bool]: ...
def check_code_width(bytes: int) -> None: ...
def train_protocol(
    data: str,
    dataset: str,
    bits: int,
    recipe: str,
    pairs: Optional[int],
    epochs: Optional[int],
    cache: Optional[str],
    seed: Optional[int],
    threads: Optional[int],
) -> Model: ...
def train_manifest(
    manifest: str,
    bits: int,
    recipe: str,
    pairs: Optional[int],
    epochs: Optional[int],
    cache: Optional[str],
    seed: Optional[int],
    threads: Optional[int],
) -> Model: ...
def random_model(
    bits: int = 32, eigenpairs: int = 300, bases: int = 150, lambda_max: float = 3650.0, seed: int = 1
) -> Model: ...
def collection_entries(path: str) -> Tuple[str, List[str]]: ...
def collection_outputs(out: str, entry: str) -> Tuple[str, str, str, str]: ...
def parse_shard(text: str) -> Tuple[int, int]: ...
def process_mesh(
    mesh: str,
    out: str,
    entry: str,
    model: Model,
    spec: bool = False,
    k: Optional[int] = None,
    threads: int = 1,
    template: Optional[Template] = None,
) -> Tuple[str, int, float, float, float, str]: ...
def remove_stale_temporaries(out: str) -> int: ...
def read_codes(path: str) -> npt.NDArray[np.uint8]: ...

class Template:
    @staticmethod
    def load(
        path: str, model: Model, orientation: bool = True, k: Optional[int] = None, threads: int = 1
    ) -> Template: ...
    @staticmethod
    def with_spectrum(
        path: str,
        model: Model,
        evals: npt.NDArray[np.float64],
        evecs: npt.NDArray[np.float64],
        orientation: bool = True,
    ) -> Template: ...
    def spectrum(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def vertices(self) -> int: ...
    @property
    def orientation(self) -> bool: ...
    @property
    def path(self) -> str: ...

class Model:
    @staticmethod
    def load(path: str) -> Model: ...
    @staticmethod
    def from_bytes_(bytes: bytes) -> Model: ...
    def to_bytes(self) -> bytes: ...
    def save(self, path: str) -> None: ...
    @property
    def bits(self) -> int: ...
    @property
    def eigenpairs(self) -> int: ...
    @property
    def path(self) -> Optional[str]: ...
    def summary(self) -> Tuple[int, float, float, Optional[int], List[int]]: ...
    def encode(
        self, evals: np.ndarray, evecs: np.ndarray, exact: bool = False, threads: Optional[int] = None
    ) -> npt.NDArray[np.uint8]: ...
