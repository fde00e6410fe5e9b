"""The learning core: tilings, profiles, GQ(λ) with sparse traces, policies and the GQ agent.

numpy only; no env, logger or RNG inside (CONVENTIONS §6). See docs/learners.md.
"""

from formation.learners.agent import AgentConfig, GQAgent
from formation.learners.gq_lambda import GQLambda, as_sparse
from formation.learners.grid import GridCoder, OffsetGridCoder
from formation.learners.policies import (
    epsilon_greedy_probabilities,
    expected_features,
    greedy_probabilities,
    importance_ratio,
    max_ties,
    sample_epsilon_greedy,
)
from formation.learners.profiles import DEFAULT_MAX_WHEEL_SPEED_M_S, PROFILES, Profile, feature_index
from formation.learners.tilings import EdgeTiling, LogTiling, UniformTiling, offset_tiling, solve_log_growth

__all__ = [
    "DEFAULT_MAX_WHEEL_SPEED_M_S",
    "PROFILES",
    "AgentConfig",
    "EdgeTiling",
    "GQAgent",
    "GQLambda",
    "GridCoder",
    "LogTiling",
    "OffsetGridCoder",
    "Profile",
    "UniformTiling",
    "as_sparse",
    "epsilon_greedy_probabilities",
    "expected_features",
    "feature_index",
    "greedy_probabilities",
    "importance_ratio",
    "max_ties",
    "offset_tiling",
    "sample_epsilon_greedy",
    "solve_log_growth",
]
