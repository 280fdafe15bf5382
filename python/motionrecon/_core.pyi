"""
motionrecon C++ core (use the motionrecon package, not this module directly)
"""
from __future__ import annotations
import collections.abc
import enum
import numpy
import numpy.typing
import typing
__all__: list[str] = ['CMU_UNIT_METRES', 'ClipSolverOptions', 'DofMap', 'FrameFlag', 'Kinematics', 'Motion', 'MultilevelBSpline', 'SegmentMass', 'Skeleton', 'SolverOptions', 'add_displacement', 'add_dof_displacement', 'best_state_paths', 'centre_of_mass_motion', 'displacement', 'dof_displacement', 'format_bvh', 'forward_kinematics_motion', 'parse_bvh', 'project', 'quat_angle', 'quat_exp', 'quat_from_matrix', 'quat_log', 'quat_multiply', 'quat_rotate', 'read_bvh', 'slerp', 'smooth_dof_displacement', 'solve_clip', 'solve_frames', 'solve_point_targets', 'solver_dof_count', 'write_bvh']
class DofMap:
    """
    Which rotations (and whether the root translation) are solver unknowns.
    
    The DOF vector is [root translation (3, if root_translation)] followed by
    theta_j for every joint with axes, in joint order; a pose is
    q_j = q_j_base * exp(B_j theta_j), root = root_base + t, with the axes B_j in
    the joint's own local frame.
    """
    def __init__(self, root_translation: bool, axes: collections.abc.Sequence[typing.Any]) -> None:
        """
        axes[j]: (k_j, 3) array of joint j's axes (k_j = 0..3) or None for a fixed joint.
        """
    def axes(self, joint: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        """
        (k, 3) unit axes of a joint, in its local frame.
        """
    def describe(self, joint_names: collections.abc.Sequence[str]) -> str:
        ...
    @property
    def joint_dofs(self) -> numpy.typing.NDArray[numpy.int32]:
        """
        (J,) number of rotational DOF per joint.
        """
    @property
    def joint_offsets(self) -> numpy.typing.NDArray[numpy.int32]:
        """
        (J,) index of each joint's first DOF in the DOF vector (-1 if none).
        """
    @property
    def num_dofs(self) -> int:
        ...
    @property
    def num_joints(self) -> int:
        ...
    @property
    def root_translation(self) -> bool:
        ...
class SegmentMass:
    """
    A body segment's mass lumped at its centre of mass.
    """
    @property
    def fraction(self) -> float:
        """
        Share of the whole body mass.
        """
    @property
    def joint(self) -> int:
        """
        Joint whose frame the centre moves with.
        """
    @property
    def local_com(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (3,) centre of mass in the joint's frame, metres.
        """
    @property
    def name(self) -> str:
        ...
class Skeleton:
    """
    An immutable articulated skeleton: joints (0 = root, parents first), rest
    offsets in metres in the parent's frame, BVH channels, End Sites, the DOF map
    and segment masses. Points are the joints followed by the End Sites.
    """
    def __init__(self, names: collections.abc.Sequence[str], parents: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], offsets: typing.Any, channels: collections.abc.Sequence[collections.abc.Sequence[str]] = [], end_site_names: collections.abc.Sequence[str] = [], end_site_parents: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex] = [], end_site_offsets: typing.Any = None) -> None:
        """
        Build a skeleton; channels default to the CMU layout (root XYZ position + ZYX rotation).
        """
    def __repr__(self) -> str:
        ...
    def joint_index(self, name: str) -> int:
        ...
    def point_index(self, name: str) -> int:
        ...
    def rest_positions(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (P, 3) positions of all points in the rest pose (identity rotations, root at the origin).
        """
    def same_topology(self, other: Skeleton) -> bool:
        ...
    def scaled(self, factor: typing.SupportsFloat | typing.SupportsIndex) -> Skeleton:
        """
        A new skeleton with every length multiplied by factor.
        """
    def with_de_leva_masses(self, names: collections.abc.Mapping[str, str]) -> Skeleton:
        """
        A new skeleton with de Leva's segment masses (docs/anthropometry.md) on its points: names maps the CMU point names of the table (Head, Head_End, Neck, Spine, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase_End, LeftArm, LeftForeArm, LeftHand, LeftFingerBase, LeftHandIndex1, and the Right ones) to this skeleton's; a name without an entry is looked up as it is.
        """
    def with_dof_map(self, dof_map: DofMap) -> Skeleton:
        """
        A new skeleton with another DOF map.
        """
    def with_file_z_up(self, z_up: bool) -> Skeleton:
        """
        A new skeleton marked as read from a Z-up file (or not): the writer turns it back Z-up.
        """
    def with_offsets(self, joint_offsets: typing.Any, end_site_offsets: typing.Any) -> Skeleton:
        """
        A new skeleton of the same topology with other rest offsets (metres).
        """
    @property
    def channels(self) -> list[list[str]]:
        """
        BVH channel names of each joint, in file order.
        """
    @property
    def dof_map(self) -> DofMap:
        ...
    @property
    def end_site_names(self) -> list[str]:
        ...
    @property
    def end_site_offsets(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (E, 3) End Site offsets, metres, in the parent joint's frame.
        """
    @property
    def end_site_parents(self) -> numpy.typing.NDArray[numpy.int32]:
        ...
    @property
    def file_unit(self) -> float:
        """
        Metres per unit of the source file.
        """
    @property
    def file_z_up(self) -> bool:
        """
        Whether the source file was Z-up (read turned Y-up; written back Z-up).
        """
    @property
    def is_cmu(self) -> bool:
        ...
    @property
    def joint_names(self) -> list[str]:
        ...
    @property
    def num_end_sites(self) -> int:
        ...
    @property
    def num_joints(self) -> int:
        ...
    @property
    def num_points(self) -> int:
        ...
    @property
    def offsets(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (J, 3) rest offsets, metres, in the parent's frame.
        """
    @property
    def parents(self) -> numpy.typing.NDArray[numpy.int32]:
        """
        (J,) parent index of each joint, -1 for the root.
        """
    @property
    def point_names(self) -> list[str]:
        """
        Names of the joints, then of the End Sites ('<parent>_End').
        """
    @property
    def segment_masses(self) -> list[SegmentMass]:
        ...
class Motion:
    """
    A skeleton sampled at a uniform rate: frame f is at f * frame_time seconds.
    root_positions (F, 3) are metres in the world frame (Y up); rotations
    (F, J, 4) are local joint rotations, unit quaternions (w, x, y, z).
    A Motion is immutable: the array properties return copies.
    """
    def __init__(self, skeleton: Skeleton, frame_time: typing.SupportsFloat | typing.SupportsIndex, root_positions: typing.Any, rotations: typing.Any) -> None:
        ...
    def __len__(self) -> int:
        ...
    def __repr__(self) -> str:
        ...
    def resample(self, fps: typing.SupportsFloat | typing.SupportsIndex) -> Motion:
        """
        The motion at another frame rate over [0, duration].
        """
    def sample(self, times: typing.Any) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]:
        """
        Poses at arbitrary times in [0, duration] (seconds): returns (root_positions (T, 3), rotations (T, J, 4)); rotations by short-arc slerp, positions linearly.
        """
    def sample_per_joint(self, times: typing.Any, frame_time: typing.SupportsFloat | typing.SupportsIndex) -> Motion:
        """
        Poses where every joint has its own time (a timewarp): times (N, J) in seconds; joint j of frame i at times[i, j] (short-arc slerp), the root position at the root joint's time. Returns a Motion with the given frame time.
        """
    def shifted_angles(self, poses: Motion, times: typing.Any, max_shift: typing.SupportsInt | typing.SupportsIndex, num_threads: typing.SupportsInt | typing.SupportsIndex = 1, shift_step: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> numpy.typing.NDArray[numpy.float64]:
        """
        (2 max_shift + 1, N, J): the full angle (radians) between joint j of poses' frame i and this motion's joint j at times[i, j] + s * shift_step (0: frame_time; clamped to the clip, sampled as sample_per_joint), s = -max_shift .. max_shift; num_threads 0: every core.
        """
    def shifted_prior_costs(self, poses: Motion, times: typing.Any, max_shift: typing.SupportsInt | typing.SupportsIndex, groups: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], num_groups: typing.SupportsInt | typing.SupportsIndex, robust_angle: typing.SupportsFloat | typing.SupportsIndex, num_threads: typing.SupportsInt | typing.SupportsIndex = 1, shift_step: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> numpy.typing.NDArray[numpy.float64]:
        """
        (num_groups, 2 max_shift + 1, N): per group g, shift s and pose frame i, the sum over the joints j with groups[j] == g of the Huber (a^2 up to robust_angle, 2 c a - c^2 beyond; robust_angle 0: a^2) of shifted_angles' angle a; groups[j] = -1 leaves joint j out. The timewarp refinement's prior cost of every shift at once.
        """
    def slice(self, begin: typing.SupportsInt | typing.SupportsIndex, end: typing.SupportsInt | typing.SupportsIndex) -> Motion:
        """
        Frames [begin, end) as a new motion with the same frame time.
        """
    def with_skeleton(self, skeleton: Skeleton) -> Motion:
        """
        The same frames on a skeleton of the same topology.
        """
    @property
    def duration(self) -> float:
        """
        Time of the last frame, seconds.
        """
    @property
    def fps(self) -> float:
        """
        1 / frame_time.
        """
    @property
    def frame_time(self) -> float:
        """
        Seconds between frames (exactly as read).
        """
    @property
    def num_frames(self) -> int:
        ...
    @property
    def num_joints(self) -> int:
        ...
    @property
    def root_positions(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (F, 3) root positions, metres (a copy).
        """
    @property
    def rotations(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (F, J, 4) local rotations (w, x, y, z) (a copy).
        """
    @property
    def skeleton(self) -> Skeleton:
        ...
class Kinematics:
    """
    Forward kinematics and its analytic Jacobian for one skeleton, with a reusable
    workspace (create one per thread). Points are the skeleton's joints followed by
    its End Sites (Skeleton.point_names).
    """
    def __init__(self, skeleton: Skeleton) -> None:
        ...
    def apply_dofs(self, base_root: typing.Any, base_rotations: typing.Any, theta: typing.Any) -> tuple:
        """
        The pose base (+) theta: (root (3,), rotations (J, 4)).
        """
    def centre_of_mass(self, root_position: typing.Any, rotations: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        (3,) centre of mass (metres) of one pose from the skeleton's segment masses.
        """
    def dof_axes(self, base_root: typing.Any, base_rotations: typing.Any, theta: typing.Any = None) -> numpy.typing.NDArray[numpy.float64]:
        """
        World axis of every DOF (N, 3) at base (+) theta.
        """
    def forward(self, root_positions: typing.Any, rotations: typing.Any, orientations: bool = False) -> typing.Any:
        """
        World positions (metres) of all points: (P, 3) for one pose (root (3,), rotations (J, 4)) or (F, P, 3) for F poses. With orientations=True returns (positions, world rotations (P, 4) or (F, P, 4), (w, x, y, z)); an End Site has its parent joint's rotation.
        """
    def jacobian(self, base_root: typing.Any, base_rotations: typing.Any, theta: typing.Any = None, points: typing.Any = None) -> tuple:
        """
        Positions (n, 3) and Jacobian (n, 3, N) of the points (names or indices; all if None) at base (+) theta with respect to the DOF vector theta (None = zeros).
        """
    @property
    def skeleton(self) -> Skeleton:
        ...
class FrameFlag(enum.IntFlag):
    """
    Status bits of a solved frame (FrameSolution.flags).
    """
    CAMERA_FALLBACK: typing.ClassVar[FrameFlag]
    CONVERGED: typing.ClassVar[FrameFlag]
    ITERATION_LIMIT: typing.ClassVar[FrameFlag]
    ROOT_IMAGE_ESTIMATED: typing.ClassVar[FrameFlag]
    SOLVER_FAILURE: typing.ClassVar[FrameFlag]
    TOO_FEW_FEATURES: typing.ClassVar[FrameFlag]
    @classmethod
    def __new__(cls, value):
        ...
    def __and__(self, other):
        ...
    def __format__(self, format_spec):
        ...
    def __invert__(self):
        ...
    def __or__(self, other):
        ...
    def __rand__(self, other):
        ...
    def __ror__(self, other):
        ...
    def __rxor__(self, other):
        ...
    def __xor__(self, other):
        ...
class SolverOptions:
    """
    Options of the per-frame pose + camera solver (paper eq. 5). Keyword arguments
    set fields by name; see docs/solver.md for what each does.
    """
    warm_start: bool
    def __copy__(self) -> SolverOptions:
        ...
    def __init__(self, **kwargs) -> None:
        ...
    def validate(self) -> str:
        """
        '' if valid, else the problem
        """
    @property
    def backend(self) -> str:
        """
        'lm' (our structured Levenberg-Marquardt, default) or 'ceres' (ceres::Problem and ceres::Solve on the same objective)
        """
    @backend.setter
    def backend(self, arg1: str) -> None:
        ...
    @property
    def estimate_focal_length(self) -> bool:
        """
        estimate the clip-wide focal length (focal_length is then ignored)
        """
    @estimate_focal_length.setter
    def estimate_focal_length(self, arg0: bool) -> None:
        ...
    @property
    def focal_length(self) -> float:
        """
        clip-wide focal length in normalised units; math.inf = weak perspective
        """
    @focal_length.setter
    def focal_length(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def focal_search_min(self) -> float:
        """
        shortest focal length the estimate considers, normalised units
        """
    @focal_search_min.setter
    def focal_search_min(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def function_tolerance(self) -> float:
        ...
    @function_tolerance.setter
    def function_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def gradient_tolerance(self) -> float:
        ...
    @gradient_tolerance.setter
    def gradient_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def loss(self) -> str:
        """
        'none', 'huber' or 'cauchy'
        """
    @loss.setter
    def loss(self, arg1: str) -> None:
        ...
    @property
    def loss_scale(self) -> float:
        """
        robust loss scale, normalised image units
        """
    @loss_scale.setter
    def loss_scale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_iterations(self) -> int:
        ...
    @max_iterations.setter
    def max_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_rounds(self) -> int:
        ...
    @max_rounds.setter
    def max_rounds(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def num_threads(self) -> int:
        """
        0 = all cores
        """
    @num_threads.setter
    def num_threads(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def parameter_tolerance(self) -> float:
        ...
    @parameter_tolerance.setter
    def parameter_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def prior_weight(self) -> float:
        """
        omega of eq. 5 (per rad^2, normalised units^2)
        """
    @prior_weight.setter
    def prior_weight(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def round_tolerance(self) -> float:
        ...
    @round_tolerance.setter
    def round_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def strategy(self) -> str:
        """
        'joint' (camera and body together, default), 'alternating' (Fig. 4) or 'camera_only' (the body stays at the reference pose)
        """
    @strategy.setter
    def strategy(self, arg1: str) -> None:
        ...
    @property
    def warm_start_chunk(self) -> int:
        ...
    @warm_start_chunk.setter
    def warm_start_chunk(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class ClipSolverOptions:
    """
    Options of the whole-clip solve (docs/reconstruct.md): eq. 5's weights, and the
    physical scales of the temporal and contact terms. Keyword arguments set fields by name.
    """
    def __copy__(self) -> ClipSolverOptions:
        ...
    def __init__(self, **kwargs) -> None:
        ...
    def validate(self) -> str:
        ...
    @property
    def backend(self) -> str:
        """
        'structured' (our Levenberg-Marquardt, default) or 'ceres' (ceres::Solve, the reference)
        """
    @backend.setter
    def backend(self, arg1: str) -> None:
        ...
    @property
    def camera_accel_sigma(self) -> float:
        """
        rad/s^2 of the camera
        """
    @camera_accel_sigma.setter
    def camera_accel_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def camera_heading_rate_sigma(self) -> float:
        """
        rad/s of the heading change's sine: how fast the camera pans about the vertical
        """
    @camera_heading_rate_sigma.setter
    def camera_heading_rate_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def camera_roll_sigma(self) -> float:
        """
        rad: how far from level the camera may roll
        """
    @camera_roll_sigma.setter
    def camera_roll_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def camera_tilt_rate_sigma(self) -> float:
        """
        rad/s of the pitch's sine: how fast the camera tilts
        """
    @camera_tilt_rate_sigma.setter
    def camera_tilt_rate_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def contact_height_sigma(self) -> float:
        """
        m an anchor may sit from the reference's height for its point
        """
    @contact_height_sigma.setter
    def contact_height_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def contact_sigma(self) -> float:
        """
        m a contact point may leave its anchor
        """
    @contact_sigma.setter
    def contact_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def distance_accel_sigma(self) -> float:
        """
        1/s^2 of gamma relative to its mean
        """
    @distance_accel_sigma.setter
    def distance_accel_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def estimate_focal_length(self) -> bool:
        """
        the focal length one more unknown, started at the given one (1/f in [0, 1 / min_focal_length])
        """
    @estimate_focal_length.setter
    def estimate_focal_length(self, arg0: bool) -> None:
        ...
    @property
    def feature_sigma(self) -> float:
        """
        normalised image units: a quantity one sigma off costs as much as a feature this far off
        """
    @feature_sigma.setter
    def feature_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def function_tolerance(self) -> float:
        ...
    @function_tolerance.setter
    def function_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def linear_iterations(self) -> int:
        """
        structured backend: conjugate-gradient iterations per step
        """
    @linear_iterations.setter
    def linear_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def linear_tolerance(self) -> float:
        """
        structured backend: conjugate gradients stop at this relative residual
        """
    @linear_tolerance.setter
    def linear_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def loss(self) -> str:
        """
        'none', 'huber' or 'cauchy'
        """
    @loss.setter
    def loss(self, arg1: str) -> None:
        ...
    @property
    def loss_scale(self) -> float:
        """
        normalised image units
        """
    @loss_scale.setter
    def loss_scale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_iterations(self) -> int:
        ...
    @max_iterations.setter
    def max_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_focal_length(self) -> float:
        """
        normalised units: the shortest focal length an estimate may take
        """
    @min_focal_length.setter
    def min_focal_length(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def num_threads(self) -> int:
        """
        structured backend: threads for the per-frame work (0: all cores)
        """
    @num_threads.setter
    def num_threads(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def pose_accel_sigma(self) -> float:
        """
        rad/s^2 of the correction theta
        """
    @pose_accel_sigma.setter
    def pose_accel_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def prior_robust_angle(self) -> float:
        """
        radians beyond which a joint's prior grows linearly (0: quadratic)
        """
    @prior_robust_angle.setter
    def prior_robust_angle(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def prior_weight(self) -> float:
        """
        omega of eq. 5
        """
    @prior_weight.setter
    def prior_weight(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def proportion_sigma(self) -> float:
        """
        log scale: how far a group of offsets (offset_groups) may be from the skeleton's
        """
    @proportion_sigma.setter
    def proportion_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def root_accel_sigma(self) -> float:
        """
        m/s^2 of the root's world path
        """
    @root_accel_sigma.setter
    def root_accel_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def root_image_accel_sigma(self) -> float:
        """
        normalised image units / s^2
        """
    @root_image_accel_sigma.setter
    def root_image_accel_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class MultilevelBSpline:
    """
    Multilevel B-spline approximation of vector-valued samples over time (paper 5.4;
    Lee, Wolberg & Shin 1997). Build with MultilevelBSpline.fit(...).
    """
    @staticmethod
    def fit(times: typing.Any, values: typing.Any, knot_spacing: typing.SupportsFloat | typing.SupportsIndex, weights: typing.Any = None, method: str = 'least_squares', domain: typing.Any = None) -> MultilevelBSpline:
        """
        Fit samples: times (K,) sorted, values (K, C) (NaN = missing), knot_spacing in the unit of the times, weights (K,) >= 0, method 'least_squares' or 'ba' (Lee-Wolberg-Shin), domain (start, end) defaulting to the sample range.
        """
    def evaluate(self, times: typing.Any, derivatives: typing.SupportsInt | typing.SupportsIndex = 0) -> typing.Any:
        """
        Values (n, C); with derivatives=1 or 2 also the first (and second) time derivatives.
        """
    @property
    def control_points(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (intervals + 3, C); control point i sits at start + (i - 1) * knot_spacing
        """
    @property
    def end(self) -> float:
        ...
    @property
    def knot_spacing(self) -> float:
        ...
    @property
    def num_channels(self) -> int:
        ...
    @property
    def num_levels(self) -> int:
        ...
    @property
    def start(self) -> float:
        ...
def add_displacement(reference: Motion, root: typing.Any, rotations: typing.Any) -> Motion:
    """
    reference (+) d (eq. 7) as a new Motion.
    """
def add_dof_displacement(reference: Motion, theta: typing.Any) -> Motion:
    """
    reference (+) theta (F, N) as a new Motion.
    """
def best_state_paths(cost: typing.Any, allowed: typing.Any, steps: typing.Any, trans: typing.Any) -> numpy.typing.NDArray[numpy.int64]:
    """
    (G, F) int: the least-cost state path of each of G problems (a Viterbi pass): cost (G, S, F) per state and frame (inf: out), from frame k - 1 to k a path moves by steps[t] states at trans[t] where allowed[g, k, t]; ties to the first step and the lowest state.
    """
def centre_of_mass_motion(motion: Motion) -> numpy.typing.NDArray[numpy.float64]:
    """
    (F, 3) centre of mass of every frame, metres (needs segment masses).
    """
def displacement(motion: Motion, reference: Motion) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]:
    """
    motion (-) reference (eq. 6): (root (F, 3) metres, rotations (F, J, 3) full-angle rotation vectors).
    """
def dof_displacement(motion: Motion, reference: Motion) -> numpy.typing.NDArray[numpy.float64]:
    """
    motion (-) reference in the DOF coordinates of the reference's DOF map: (F, N).
    """
def format_bvh(motion: Motion, decimals: typing.SupportsInt | typing.SupportsIndex = 6, euler: str = 'continuous_root', unit: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> str:
    ...
def forward_kinematics_motion(motion: Motion) -> numpy.typing.NDArray[numpy.float64]:
    """
    (F, P, 3) world positions of all points of every frame, metres.
    """
def parse_bvh(text: str, name: str = '<string>', scale: typing.SupportsFloat | typing.SupportsIndex = 0.0, up_axis: str = 'auto') -> Motion:
    """
    Parse BVH text; name is used in error messages.
    """
def project(points: typing.Any, rotation: typing.Any, gamma: typing.SupportsFloat | typing.SupportsIndex, root_image: typing.Any, focal_length: typing.SupportsFloat | typing.SupportsIndex = ...) -> numpy.typing.NDArray[numpy.float64]:
    """
    Project root-relative points (3,) or (N, 3) with the reduced camera (camera.h): (2,) or (N, 2).
    """
def quat_angle(a: typing.Any, b: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
    """
    Geodesic angle (radians, [0, pi]) between rotations a and b, shapes (..., 4).
    """
def quat_exp(v: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
    """
    Rotation vectors (..., 3) (axis * full angle, radians) -> unit quaternions (..., 4) (w, x, y, z).
    """
def quat_from_matrix(m: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
    """
    Unit quaternions (..., 4) (w, x, y, z), w >= 0, of rotation matrices m (..., 3, 3).
    """
def quat_log(q: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
    """
    Unit quaternions (..., 4) (w, x, y, z) -> rotation vectors (..., 3) on the short arc (|v| <= pi).
    """
def quat_multiply(a: typing.Any, b: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
    """
    Hamilton products a * b (apply b, then a), shapes (..., 4).
    """
def quat_rotate(q: typing.Any, v: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
    """
    Vectors v (..., 3) rotated by unit quaternions q (..., 4) (w, x, y, z).
    """
def read_bvh(path: str, scale: typing.SupportsFloat | typing.SupportsIndex = 0.0, up_axis: str = 'auto') -> Motion:
    """
    Read a BVH file; scale = metres per file unit, 0 to infer it; up_axis 'auto', 'y' or 'z'.
    """
def slerp(a: typing.Any, b: typing.Any, t: typing.SupportsFloat | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
    """
    Short-arc spherical interpolation from a (t = 0) to b (t = 1), shapes (..., 4) (w, x, y, z).
    """
def smooth_dof_displacement(reference: Motion, sample_times: typing.Any, theta: typing.Any, knot_spacing: typing.SupportsFloat | typing.SupportsIndex, weights: typing.Any = None, method: str = 'least_squares') -> Motion:
    """
    Eq. 8: fit the DOF displacement samples (K, N) at sample_times (seconds) with multilevel B-splines (knot_spacing in seconds) and return reference (+) d(t) at every reference frame.
    """
def solve_clip(skeleton: Skeleton, reference_rotations: typing.Any, features: typing.Any, confidences: typing.Any, points: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], theta: typing.Any, cameras: typing.Any, root_positions: typing.Any, contacts: collections.abc.Sequence[tuple[typing.SupportsInt | typing.SupportsIndex, typing.SupportsInt | typing.SupportsIndex, typing.SupportsInt | typing.SupportsIndex, typing.SupportsFloat | typing.SupportsIndex]], frame_time: typing.SupportsFloat | typing.SupportsIndex, focal_length: typing.SupportsFloat | typing.SupportsIndex, options: ClipSolverOptions, offset_groups: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex] = [], log_scales: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex] = [], prior_scales: typing.Any = None, prior_spread: typing.Any = None) -> dict:
    """
    Low-level entry of motionrecon.clip.solve_clip (use that). contacts: (point, first frame, last frame, height). offset_groups: per skeleton point its offset's group of the estimated proportions (-1: none; empty: proportions held), log_scales: where they start. prior_scales: (frames, joints) factors on the prior's weight (None: 1). prior_spread: (frames, solver DOF) the reference timing's spread of each joint's pose in prior sigmas (None: none).
    """
def solve_frames(skeleton: Skeleton, reference_rotations: typing.Any, features: typing.Any, confidences: typing.Any, points: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], options: SolverOptions, initial_cameras: typing.Any = None) -> dict:
    """
    Low-level entry of motionrecon.solver.solve_frames (use that).
    """
def solve_point_targets(motion: Motion, frames: typing.Any, points: typing.Any, targets: typing.Any, dofs: typing.Any, iterations: typing.SupportsInt | typing.SupportsIndex = 3, damping: typing.SupportsFloat | typing.SupportsIndex = 0.0001) -> numpy.typing.NDArray[numpy.float64]:
    """
    Damped least-squares IK per target (frame, point, world position): the change (T, len(dofs)) of the given DOF that puts each point on its target (point_targets.h).
    """
def solver_dof_count(skeleton: Skeleton) -> int:
    """
    Length of the solver's DOF vector: the skeleton's DOF map without root translation.
    """
def write_bvh(motion: Motion, path: str, decimals: typing.SupportsInt | typing.SupportsIndex = 6, euler: str = 'continuous_root', unit: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> None:
    """
    Write a BVH file atomically (a temporary file, then a rename).
    """
CMU_UNIT_METRES: float = 0.056444
