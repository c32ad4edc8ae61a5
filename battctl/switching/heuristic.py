"""A state-feedback charging rule extracted from DDP's optimal trajectories (thesis Sec. 4.3.4).

The thesis designs its heuristic (Fig. 4.4) in two steps: simulate the optimal trajectories
from a family of initial conditions, then label regions of the SOC plane by the switch
configuration the trajectories use there, choosing for regions no trajectory enters "a switch
configuration that steers the state toward an optimal trajectory"; the rule is started at the
last possible time.  This module does the same by procedure rather than by hand:

1. solve the DDP once for the horizon, simulate the optimal schedule from every initial state of
   a family, and keep the (state, configuration) pairs of the charging phase (from the first
   non-idle step until every cell reaches the target; idle steps inside it are dropped);
2. label every node of a labelling grid by majority vote of the pairs in its cell; a node with no
   pair takes the label of the nearest pair (nearest-neighbour in SOC space, which points the
   state at the closest optimal trajectory);
3. run the rule from the last step at which the remaining charge can still be delivered at the
   pack current: before it every switch stays open, after the target every switch opens again.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import as_array
from .ddp import DDPSolution
from .model import SwitchedCells, Trajectory, simulate_schedule


MAX_LABEL_NODES = 4_000_000  # the default labelling grid's size limit (votes: nodes x configurations int32)


@dataclass(frozen=True)
class HeuristicRule:
    """Time-invariant feedback map plus a start time.

    Attributes
    ----------
    axes : tuple of 1-D arrays, the labelling grid (one axis per cell)
    labels : int array on the grid, the configuration to use at each node while charging
    pack : SwitchedCells
    pack_current_A : float, the (charging) pack current the rule was extracted for
    samples : (m, N) array of the states the labels come from, with ``sample_configs`` (m,)
    """

    axes: tuple
    labels: np.ndarray
    pack: SwitchedCells
    pack_current_A: float
    samples: np.ndarray
    sample_configs: np.ndarray

    def steps_needed(self, soc) -> int:
        """Steps needed to bring every cell from ``soc`` to the target at the pack current."""
        q = self.pack.cell.capacity_Ah * 3600.0
        need = np.clip(self.pack.soc_target - np.asarray(soc, dtype=float), 0.0, None).sum() * q
        return int(np.ceil(need / (abs(self.pack_current_A) * self.pack.dt_s) - 1e-9))

    def label(self, soc) -> int:
        """Configuration of the node nearest to ``soc``."""
        idx = tuple(int(np.argmin(np.abs(ax - z))) for ax, z in zip(self.axes, soc))
        return int(self.labels[idx])

    def policy(self, horizon: int):
        """Feedback law ``(k, soc) -> configuration`` for a horizon of ``horizon`` steps."""
        state = {"started": False}

        def law(k: int, soc) -> int:
            soc = np.asarray(soc)
            if np.all(soc >= self.pack.soc_target - 1e-9):
                return 0
            if not state["started"] and horizon - k > self.steps_needed(soc):
                return 0                      # wait: start at the last possible time
            state["started"] = True
            return self.label(soc)

        return law

    def simulate(self, soc0, pack_current_A) -> Trajectory:
        """Simulate the rule on the control model."""
        i0 = as_array(pack_current_A, "pack_current_A", ndim=1, min_size=1)
        return simulate_schedule(self.pack, soc0, i0, policy=self.policy(len(i0)))


def extract_rule(solution: DDPSolution, initial_states, axes=None) -> HeuristicRule:
    """Extract a :class:`HeuristicRule` from optimal trajectories (see the module docstring).

    Parameters
    ----------
    solution : DDPSolution
        A DDP solution for a constant charging pack current.
    initial_states : array_like, shape (m, N)
        The family of initial conditions whose optimal trajectories are labelled.
    axes : sequence of 1-D arrays, optional
        Labelling grid (default: the DDP's own grid, thinned only where it has more than
        ``MAX_LABEL_NODES`` nodes).  A coarser grid cannot resolve the last steps, where the optimum
        equalises the cells onto the target: on the 0.0014-SOC grid of Table 4.1, 103 nodes per axis
        left the rule 2.3e-4 SOC off the target with the k_n x 10 cell, the DDP grid 0.
    """
    i0 = np.unique(solution.pack_current_A)
    if len(i0) != 1 or i0[0] >= 0:
        raise ValueError("solution: extraction needs a DDP solution for one constant charging current")
    z0s = as_array(initial_states, "initial_states", ndim=2)
    pack = solution.pack
    if z0s.shape[1] != pack.n_cells:
        raise ValueError(f"initial_states: expected {pack.n_cells} columns, got {z0s.shape[1]}")
    states, configs = [], []
    for z0 in z0s:
        traj = solution.simulate(z0)
        active = np.nonzero(traj.config != 0)[0]
        if len(active) == 0:
            continue
        k0 = active[0]
        done = np.all(traj.soc[1:] >= pack.soc_target - 1e-9, axis=1)
        k1 = int(np.argmax(done)) + 1 if done.any() else len(traj.config)
        # idle steps inside the charging phase are the optimum spending slack the rule does not
        # have (it starts at the last possible time): label only charging configurations, or an
        # idle label reached after the start would stop the charge for good
        keep = traj.config[k0:k1] != 0
        states.append(traj.soc[k0:k1][keep])
        configs.append(traj.config[k0:k1][keep])
    if not states:
        raise ValueError("initial_states: no optimal trajectory charges; nothing to label")
    S = np.concatenate(states)
    C = np.concatenate(configs)
    if axes is None:
        step = 1
        while np.prod([len(ax[::step]) for ax in solution.axes], dtype=float) > MAX_LABEL_NODES:
            step += 1
        axes = [ax[::step] for ax in solution.axes]
    axes = tuple(np.asarray(a, dtype=float) for a in axes)
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, pack.n_cells)
    # majority vote of the samples nearest to each node ...
    node_of = np.zeros(len(S), dtype=np.int64)
    strides = [int(np.prod([len(a) for a in axes[j + 1:]])) for j in range(pack.n_cells)]
    for j, ax in enumerate(axes):
        node_of += np.abs(S[:, j][:, None] - ax[None, :]).argmin(axis=1) * strides[j]
    votes = np.zeros((len(mesh), pack.n_configs), dtype=np.int32)
    np.add.at(votes, (node_of, C), 1)
    labels = votes.argmax(axis=1)
    # ... and the nearest sample's configuration where no sample falls
    empty = votes.sum(axis=1) == 0
    if empty.any():
        from scipy.spatial import cKDTree

        labels[empty] = C[cKDTree(S).query(mesh[empty])[1]]
    return HeuristicRule(axes, labels.reshape(tuple(len(a) for a in axes)), pack, float(i0[0]), S, C)
