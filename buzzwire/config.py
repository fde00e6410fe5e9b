"""Validated, frozen parameters of the buzz-wire env (thesis Table C.3 plus frame/observation).

Field names and defaults are Table C.3's; lengths are in the thesis' (unstated) length unit,
the same for every length field; angles in rad; rewards dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from buzzwire.wires import WIRE_SETS, WIRES

RESET_MODES = ("prev_pos", "checkpoint", "start")
"""Where the loop goes after a hit: stay, last checkpoint reached, or the starting pose."""

OBSERVATIONS = ("features", "image")
"""Observation kinds: the one-hot features, or a camera crop plus the end-effector pose."""

ROI_ENDS = ("last_point", "extended")
"""Where phi's point I4 is once the wire ends inside the ROI disc (buzzwire.features)."""


@dataclass(frozen=True)
class BuzzWireConfig:
    """Every constructor argument of :class:`buzzwire.env.BuzzWireEnv` except ``render_mode``."""

    amp_max: float = 10.0
    """a_max: maximum amplitude of the sine wires."""
    diameter: float = 10.0
    """d_loop: diameter of the loop (its extent along the lateral axis w)."""
    distance_roi: float = 5.0
    """d_roi: radius of the half circle ahead of the loop that defines the wire angle phi."""
    eval_episodes: int | None = None
    """n_eval: if set, resets cycle through this many fixed validation wires (wires.validation_wires)."""
    goal: float = 100.0
    """d_goal: distance from the start to the finish point."""
    length: float = 1.0
    """t_loop: thickness of the loop (its extent along the longitudinal axis u)."""
    n_checkpoints: int = 1
    """n_check: number of checkpoints, evenly spaced in wire index strictly between start and goal."""
    n_ele_wall: int = 1000
    """n_wall: total number of points of the two end walls (half each); 0 = no walls."""
    n_ele_wire: int = 1000
    """n_wire: number of points of a generated wire."""
    n_enc_angle: int = 11
    """n_phi: number of one-hot segments of the wire angle phi over [-pi/2, pi/2]."""
    n_enc_circle: int = 21
    """n_theta: number of one-hot segments of the loop heading theta over the full circle."""
    n_enc_line: int = 9
    """n_d: number of one-hot segments of each of the edges BD and AC."""
    n_waves_max: float = 2.0
    """n_waves: maximum number of sine periods over the goal distance."""
    obs_ele_h: int = 32
    """h_obs: camera image height, pixels."""
    obs_ele_w: int = 32
    """w_obs: camera image width, pixels."""
    obs_pixel_size_h: float = 1.0
    """h_px: world height of one camera pixel."""
    obs_pixel_size_w: float = 1.0
    """w_px: world width of one camera pixel."""
    percent_sine: float = 0.5
    """Probability that a 'switched' wire is a sine wire (else a corner wire)."""
    reset_mode: str = "prev_pos"
    """After a hit: 'prev_pos' (stay), 'checkpoint' (last checkpoint pose) or 'start'."""
    reward_checkpoint: float = 0.0
    """r_check: reward the first time each checkpoint is reached."""
    reward_finish: float = 1000.0
    """r_finish: reward for reaching the finish without a hit."""
    reward_hit: float = -100.0
    """r_hit: reward for a move that hits the wire or a wall (should be negative)."""
    reward_progress: float = 0.0
    """r_progress: progress reward; each step earns r_progress / n_wire * (i_k - i_k-1)."""
    seed: int | None = None
    """If set, every episode uses the single wire drawn from default_rng(seed)."""
    thickness: float = 1.0
    """r_wire: radius of the wire; a corner closer than this to a wire or wall point is a hit."""
    theta_step: float = math.pi / 36.0
    """theta_step: rotation of one rotating action, rad."""
    wire_set: str = "switched"
    """'sine', 'corner', 'switched', or a name in wires.WIRES (that fixed wire every episode)."""
    x_step: float = 1.0
    """u_step: longitudinal (or x, in the global frame) translation of one action."""
    y_step: float = 1.0
    """w_step: lateral (or y, in the global frame) translation of one action."""
    frame: str = "local"
    """'local': moves along the loop's axes (u, w), eq. 4.2; 'global': moves along x, y."""
    observation: str = "features"
    """'features' (one-hot MultiBinary) or 'image' (Dict of camera crop and loop pose)."""
    roi_end: str = "last_point"
    """Where phi looks once the wire ends inside the disc of radius distance_roi: 'last_point'
    (the wire's last point) or 'extended' (the last segment continued straight on); not in
    Table C.3, see buzzwire.features."""

    def __post_init__(self) -> None:
        choices = {
            "reset_mode": RESET_MODES,
            "frame": ("local", "global"),
            "observation": OBSERVATIONS,
            "roi_end": ROI_ENDS,
            "wire_set": WIRE_SETS + tuple(WIRES),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        positive = ("diameter", "distance_roi", "goal", "length", "thickness", "obs_pixel_size_h", "obs_pixel_size_w")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("n_enc_angle", "n_enc_circle", "n_enc_line", "obs_ele_h", "obs_ele_w"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.n_ele_wire < 2:
            raise ValueError(f"n_ele_wire must be >= 2, got {self.n_ele_wire}")
        if self.n_checkpoints < 0:
            raise ValueError(f"n_checkpoints must be >= 0, got {self.n_checkpoints}")
        if self.eval_episodes is not None and self.eval_episodes < 1:
            raise ValueError(f"eval_episodes must be None or >= 1, got {self.eval_episodes}")
        if not 0.0 <= self.percent_sine <= 1.0:
            raise ValueError(f"percent_sine must be in [0, 1], got {self.percent_sine}")

    @property
    def corner_reach(self) -> float:
        """Distance from the loop centre to each inner corner."""
        return math.hypot(self.diameter / 2.0, self.length / 2.0)

    @property
    def wall_gap(self) -> float:
        """Distance of each wall beyond its wire end: from the start, one step back along the wire
        is free (clearance r_wire + x_step / 2) and a second one hits."""
        return self.length / 2.0 + self.thickness + 1.5 * self.x_step

    @property
    def wall_half_length(self) -> float:
        """Half-length of each wall: beyond the farthest a corner can get from the wire (~d - r)."""
        return self.diameter + self.thickness

    @property
    def feature_sizes(self) -> tuple[int, int, int, int]:
        """Sizes of the one-hot blocks (d_BD, d_AC, theta, phi)."""
        return (self.n_enc_line, self.n_enc_line, self.n_enc_circle, self.n_enc_angle)

    @property
    def n_features(self) -> int:
        """Length of the feature observation."""
        return sum(self.feature_sizes)
