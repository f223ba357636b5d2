"""suav: stochastic drift counteraction optimal control of a fuel-cell hybrid small UAV.

Python bindings of the Rust crates ``suav`` and ``sdcoc`` (Zhang, Kolmanovsky and Amini 2021):
configurations, missions and their Markov chain, value iteration, the lookahead policy in
closed loop, baselines and the paper's protocol. Solves and simulations release the GIL;
Ctrl-C stops a solve (``KeyboardInterrupt``). Errors: ``ValueError`` (bad values, files,
folders; the CLI's message), ``OSError`` and its subclasses (files that cannot be read or
written), ``KeyError``/``IndexError`` (a dotted key that is not there), ``TypeError`` (a
Python value that has no TOML form), ``ArithmeticError`` (a value that is not finite).
"""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
SOLUTION_FOLDER_FORMAT: int

_Path = Union[str, PathLike]
_ArrayLike = npt.ArrayLike

def default_toml() -> str:
    """The documented default configuration file (what ``suav config init`` writes)."""

class Config:
    """The tool's configuration (the TOML file of ``suav --config``).

    ``Config()`` is the tool's default (the paper's setup with the SOC grid graded toward both
    bounds, the fuel grid toward M_FR,min and 46 P_FC points); ``Config.paper()`` the paper's
    exact one. Keys are dotted
    (``solver.delta``, ``mission.sources[0].path``); every change is checked as a file is.
    """

    def __init__(self) -> None: ...
    @staticmethod
    def paper() -> "Config":
        """The paper's exact setup (its uniform state grid)."""
    @staticmethod
    def from_toml(path: _Path) -> "Config":
        """Reads a TOML file; relative mission paths are relative to its folder."""
    @staticmethod
    def from_toml_str(text: str, origin: str = "<string>") -> "Config":
        """Parses a TOML document."""
    @staticmethod
    def from_dict(d: Dict[str, Any]) -> "Config":
        """A configuration from a dict laid out like the file; what it leaves out is default."""
    def to_dict(self) -> Dict[str, Any]:
        """The configuration as a dict laid out like the file."""
    def to_toml(self) -> str:
        """The configuration as TOML (readable by ``suav --config``)."""
    def save(self, path: _Path) -> None:
        """Writes the TOML file atomically."""
    def get(self, key: str) -> Any:
        """The value at a dotted key (``KeyError`` where there is none)."""
    def set(self, key: str, value: Any) -> None:
        """Sets a dotted key; ``ValueError`` with the CLI's message if the result is invalid."""
    def update(self, values: Dict[str, Any]) -> None:
        """Sets several dotted keys, checked together."""
    def copy(self) -> "Config": ...
    def __getitem__(self, key: str) -> Any: ...
    def __setitem__(self, key: str, value: Any) -> None: ...
    def __eq__(self, other: object) -> bool: ...

class Chain:
    """A Markov chain of operating variables (paper eqs. 34-35)."""

    n_cells: int
    axes: List[str]
    representatives: npt.NDArray[np.float64]
    """Each cell's mean sample, shape (n_cells, n_axes)."""
    centres: npt.NDArray[np.float64]
    counts: npt.NDArray[np.int64]
    occupied: npt.NDArray[np.int64]
    """The occupied cells: the solver's disturbance states, in order."""
    def transition_matrix(self) -> npt.NDArray[np.float64]:
        """The dense transition matrix over all cells, shape (n_cells, n_cells)."""
    def transition_coo(
        self,
    ) -> Tuple[Tuple[npt.NDArray[np.float64], Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]], Tuple[int, int]]:
        """``scipy.sparse.coo_array(*chain.transition_coo())``."""
    def to_dict(self) -> Dict[str, Any]:
        """The chain as ``chain.json`` holds it."""

class Mission:
    """A built mission: one value per sample at a constant time step (paper Section 5.1)."""

    config: Config
    time_step_s: float
    t_s: npt.NDArray[np.float64]
    motor_power_w: npt.NDArray[np.float64]
    gamma_deg: npt.NDArray[np.float64]
    @staticmethod
    def default(config: Optional[Config] = None) -> "Mission":
        """The mission of the configuration's sources (none: the built-in one)."""
    @staticmethod
    def from_arrays(
        time_s: _ArrayLike,
        speed_mps: _ArrayLike,
        distance_m: Optional[_ArrayLike] = None,
        elevation_m: Optional[_ArrayLike] = None,
        config: Optional[Config] = None,
        name: str = "<arrays>",
    ) -> "Mission":
        """A mission from a speed trace and optionally an elevation profile (default: the
        built-in Appalachian profile); the trace is repeated ``mission.repetitions`` times."""
    @staticmethod
    def from_files(
        *,
        speed: Optional[_Path] = None,
        elevation: Optional[_Path] = None,
        gpx: Optional[_Path] = None,
        power_trace: Optional[_Path] = None,
        ulog: Optional[_Path] = None,
        end: str = "stop",
        config: Optional[Config] = None,
    ) -> "Mission":
        """A mission from files, as the CLI's source flags."""
    @staticmethod
    def from_csv(path: _Path, config: Optional[Config] = None) -> "Mission":
        """A mission read back from a ``mission.csv``."""
    def samples(self) -> Dict[str, npt.NDArray[np.float64]]:
        """The samples as a dict of arrays (``pandas.DataFrame(m.samples())``)."""
    def summary(self) -> Dict[str, Any]: ...
    def chain(self, config: Optional[Config] = None) -> Chain:
        """The Markov chain of the mission, binned by ``[mission.chain]``."""
    def __len__(self) -> int: ...

class Solution:
    """A solved endurance problem (value iteration, paper Section 4)."""

    value: npt.NDArray[np.float64]
    """V(w, SOC, M_FR, P_FC), shape (n_w, n_soc, n_fuel, n_p_fc)."""
    policy: npt.NDArray[np.int64]
    """Greedy control index into ``controls``; -1 where inadmissible."""
    controls: List[int]
    dims: Tuple[str, str, str, str]
    coords: Dict[str, npt.NDArray[Any]]
    """``xarray.DataArray(s.value, dims=s.dims, coords=s.coords)``."""
    axes: List[npt.NDArray[np.float64]]
    operating_points: npt.NDArray[np.float64]
    residuals: npt.NDArray[np.float64]
    initial_distribution: npt.NDArray[np.float64]
    report: Dict[str, Any]
    """iterations, final_residual, termination, converged, seconds, solve_seconds, sweeps,
    stop_tolerance, bounds, verified, unverified, delta, epsilon, method, precision."""
    config: Config
    mission: Mission
    chain: Chain
    def predict(
        self, soc: _ArrayLike, m_fr_g: Optional[_ArrayLike] = None, p_fc_w: Optional[_ArrayLike] = None
    ) -> npt.NDArray[np.float64]:
        """The predicted value [s] from states (broadcast), over the w0 distribution."""
    def control(
        self, soc: _ArrayLike, m_fr_g: _ArrayLike, p_fc_w: _ArrayLike, w: _ArrayLike
    ) -> npt.NDArray[np.int64]:
        """The lookahead policy's control (-1, 0, +1) at states and disturbance states."""
    def save(self, path: _Path, force: bool = False) -> None:
        """Saves the solution folder (``suav simulate --solution`` reads it)."""
    @staticmethod
    def load(path: _Path) -> "Solution":
        """Loads a folder written by ``suav solve`` or ``Solution.save``."""
    def to_mat(self, path: _Path) -> None:
        """Writes a MATLAB MAT-file (v7): value, policy, axes, chain, settings."""

class Simulation:
    """Closed-loop flights from one start (paper Section 5.3)."""

    exit_s: npt.NDArray[np.float64]
    exit_cause: List[str]
    mean_exit_s: float
    std_exit_s: float
    ci95_s: Tuple[float, float]
    censored: int
    x0: Tuple[float, float, float]
    predicted_value_s: Optional[float]
    trajectory: Dict[str, npt.NDArray[Any]]
    def records(self) -> List[Dict[str, Any]]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def __len__(self) -> int: ...

def solve(
    config: Optional[Config] = None,
    *,
    mission: Optional[Mission] = None,
    delta: Optional[float] = None,
    method: Optional[str] = None,
    epsilon: Optional[float] = None,
    max_iterations: Optional[int] = None,
    precision: Optional[str] = None,
    gamma_zero: bool = False,
    progress: Optional[Callable[[int, float, float], Any]] = None,
) -> Solution:
    """Solves the endurance problem (as ``suav solve``). ``method``: fast, reference,
    gauss_seidel or policy_iteration; ``progress(iteration, residual, seconds)``."""

def simulate(
    solution: Solution,
    soc0: float = 0.8,
    *,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    m_fr0_g: Optional[float] = None,
    p_fc0_w: Optional[float] = None,
    replay: bool = False,
) -> Simulation:
    """Flies the policy in closed loop (as ``suav simulate``)."""

def compare(
    solutions: Sequence[Solution], *, runs: Optional[int] = None, seed: Optional[int] = None, grid_dp: int = 0
) -> List[Dict[str, Any]]:
    """Every strategy on the same disturbance sequences, with the clairvoyant bound."""

def reproduce(
    config: Optional[Config] = None,
    *,
    deltas: Sequence[float] = (0.95, 1.0),
    quick: bool = False,
    table2: bool = False,
) -> Dict[str, Any]:
    """The paper's scenarios: ``{"scenarios": [...], "solutions": {delta: Solution}}``; with
    ``table2``, also ``"table2"``: the rows of the paper's Table 2 (level flight, each discount
    factor solved from V_0 = 0 and flown from SOC_0 = 0.21, 0.2 and 0.8), as ``suav reproduce``
    computes them."""
