"""The simulated 2D laser scanner, with MVSim's conventions and noise model.

Why a class: a scanner has state that must persist between scans (its random generator, and
buffers reused so a scan allocates nothing but its result). The geometry lives in
:mod:`practica.sim.raycast`; this module adds the sensor: where it is mounted, which directions
its rays take and how its readings are corrupted.

MVSim conventions (``Sensors/LaserScanner.cpp`` and MRPT's ``CObservation2DRangeScan``):

* ray ``i`` points at ``angle_min + i * angle_increment`` in the *sensor* frame, counter-clockwise,
  with ``angle_min = -fov/2`` and ``angle_increment = fov / (nrays - 1)``; at 360 degrees the first
  and last rays therefore coincide;
* the sensor pose is the vehicle pose composed with the mounting pose (``<pose>`` / ``<pose_3d>``);
* a ray that hits nothing reads exactly ``max_range``;
* a hit gets zero-mean Gaussian noise of ``range_std_noise`` metres; every ray's direction gets
  Gaussian noise of ``angle_std_noise`` radians. (MVSim perturbs the direction only in its grid
  pass, not in its Box2D pass; here one perturbed direction is used for the whole ray, so grids and
  obstacles agree.) Noisy hits are clipped to ``[range_min, max_range]``;
* the vehicle's own body is not seen: do not pass its footprint among the dynamic segments.

``raytrace_3d`` and the sensor height are ignored: the scan is a horizontal plane through
everything (2D mode).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .raycast import SegmentSet, StaticScene, cast_batch
from .spec import LaserSpec, Pose2D

__all__ = ["LaserScanner", "scan_batch", "sensor_world_pose"]


def sensor_world_pose(x: float, y: float, yaw: float, mount: Pose2D) -> tuple[float, float, float]:
    """World pose (x m, y m, yaw rad) of a sensor mounted at ``mount`` on a vehicle at (x, y, yaw).

    SE(2) composition vehicle (+) mount; the yaw is wrapped to [-pi, pi].
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return (
        x + c * mount.x - s * mount.y,
        y + s * mount.x + c * mount.y,
        math.remainder(yaw + mount.yaw, math.tau),
    )


@njit(cache=True, fastmath=False)
def _ray_angles(base, yaw, noise, std, out):
    """out = yaw + base + std * noise (world-frame ray directions, rad)."""
    for i in range(len(base)):
        out[i] = yaw + base[i] + std * noise[i]


@njit(cache=True, fastmath=False)
def _finish_ranges(ranges, noise, std, range_min, range_max, out):
    """Noise on hits only, clipped to [range_min, range_max]; no-hit stays exactly range_max."""
    for i in range(len(ranges)):
        r = ranges[i]
        if r >= range_max:
            out[i] = range_max
        else:
            r += std * noise[i]
            if r < range_min:
                r = range_min
            elif r > range_max:
                r = range_max
            out[i] = r


class LaserScanner:
    """A 2D scanner following ``spec``, drawing its noise from ``rng``.

    Scans are deterministic for a given generator state: every scan draws exactly ``2 * nrays``
    standard normals (angles first, then ranges), whatever the rays hit and whether the standard
    deviations are zero, so the random stream never depends on the geometry.

    Args:
        spec: the sensor as the world file declares it (angles in radians, distances in metres).
        rng: the generator this scanner owns; give each scanner its own (``rng.spawn``) so adding a
            sensor does not change the others' noise.
    """

    def __init__(self, spec: LaserSpec, rng: np.random.Generator):
        if spec.nrays < 2:
            raise ValueError(f"laser {spec.name!r}: nrays must be >= 2 (MVSim requires it), "
                             f"got {spec.nrays}")
        if not spec.max_range > 0:
            raise ValueError(f"laser {spec.name!r}: max_range must be > 0, got {spec.max_range}")
        if spec.range_std_noise < 0 or spec.angle_std_noise < 0:
            raise ValueError(f"laser {spec.name!r}: noise standard deviations must be >= 0")
        self.spec = spec
        self.rng = rng
        n = spec.nrays
        # Sensor-frame directions, computed as ROS users will reconstruct them.
        self._base = spec.angle_min + spec.angle_increment * np.arange(n, dtype=np.float64)
        self._angles = np.empty(n, dtype=np.float64)
        self._ranges = np.empty(n, dtype=np.float64)
        self._noise_a = np.empty(n, dtype=np.float64)
        self._noise_r = np.empty(n, dtype=np.float64)

    # --- sensor_msgs/LaserScan fields (sensor frame) -------------------------------------------
    @property
    def angle_min(self) -> float:
        """Direction of ``ranges[0]`` in the sensor frame (rad): ``-fov/2``."""
        return self.spec.angle_min

    @property
    def angle_max(self) -> float:
        """Direction of the last ray (rad): ``+fov/2``."""
        return self.spec.angle_min + (self.spec.nrays - 1) * self.spec.angle_increment

    @property
    def angle_increment(self) -> float:
        """Angle between consecutive rays (rad): ``fov / (nrays - 1)``."""
        return self.spec.angle_increment

    @property
    def range_min(self) -> float:
        """Shortest reported range (m)."""
        return self.spec.range_min

    @property
    def range_max(self) -> float:
        """Longest reported range (m); also the reading of a ray that hits nothing."""
        return self.spec.max_range

    @property
    def nrays(self) -> int:
        return self.spec.nrays

    @property
    def angles(self) -> np.ndarray:
        """Noise-free ray directions in the sensor frame (rad), a read-only view."""
        v = self._base.view()
        v.flags.writeable = False
        return v

    def sensor_pose(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """World pose of the sensor for the vehicle pose (x m, y m, yaw rad)."""
        return sensor_world_pose(x, y, yaw, self.spec.pose)

    def scan(self, scene: StaticScene, x: float, y: float, yaw: float,
             dynamic_segments: SegmentSet | np.ndarray | None = None) -> np.ndarray:
        """One noisy scan (float32 ranges in m, ``nrays`` long) from the **vehicle** pose (x, y, yaw).

        ``dynamic_segments`` are the moving obstacles of the moment (other vehicles' footprints,
        movable blocks), never this vehicle's own body.
        """
        spec = self.spec
        pose = spec.pose
        c, s = math.cos(yaw), math.sin(yaw)
        sx = x + c * pose.x - s * pose.y
        sy = y + s * pose.x + c * pose.y
        self.rng.standard_normal(out=self._noise_a)
        self.rng.standard_normal(out=self._noise_r)
        _ray_angles(self._base, yaw + pose.yaw, self._noise_a, spec.angle_std_noise, self._angles)
        scene.cast(sx, sy, self._angles, spec.max_range, dynamic_segments, out=self._ranges)
        out = np.empty(spec.nrays, dtype=np.float32)
        # Clipped in float64; float32 rounding is monotonic, so readings stay within
        # [float32(range_min), float32(max_range)] and a no-hit is exactly float32(max_range).
        _finish_ranges(self._ranges, self._noise_r, spec.range_std_noise,
                       float(spec.range_min), float(spec.max_range), out)
        return out


@njit(cache=True, fastmath=False)
def _scan_batch_kernel(origins, yaws, offsets, bases, std_a, noise_a, std_r, noise_r, range_min,
                       max_ranges, skip, cells, gfloat, gint, sseg, sstarts, sbounds, dseg,
                       dstarts, dbounds, angles, ranges, out):
    """Ray directions, casting and noisy float32 readings of several scans (see scan_batch)."""
    for j in range(origins.shape[0]):
        a0 = offsets[j]
        a1 = offsets[j + 1]
        _ray_angles(bases[a0:a1], yaws[j], noise_a[a0:a1], std_a[j], angles[a0:a1])
    cast_batch(origins, angles, offsets, max_ranges, skip, cells, gfloat, gint, sseg, sstarts,
               sbounds, dseg, dstarts, dbounds, ranges)
    for j in range(origins.shape[0]):
        a0 = offsets[j]
        a1 = offsets[j + 1]
        _finish_ranges(ranges[a0:a1], noise_r[a0:a1], std_r[j], range_min[j], max_ranges[j],
                       out[a0:a1])


def scan_batch(scanners: list[LaserScanner], poses: list[tuple[float, float, float]],
               own_groups: list[int], scene: StaticScene,
               dynamic: SegmentSet) -> list[np.ndarray]:
    """One noisy scan per scanner, all cast in a single compiled call.

    ``poses`` are the vehicle poses (x m, y m, yaw rad); ``own_groups[j]`` is the dynamic group
    of scanner j's own vehicle, which it does not see (-1: none). ``dynamic`` must be refreshed.
    Each scanner draws its noise from its own generator exactly as :meth:`LaserScanner.scan`
    does (angles, then ranges), so a batch and one-by-one scans give identical readings.
    Returns one float32 array per scanner (views of one fresh array).
    """
    n = len(scanners)
    counts = [sc.spec.nrays for sc in scanners]
    offsets = np.zeros(n + 1, dtype=np.int64)
    offsets[1:] = np.cumsum(counts)
    total = int(offsets[-1])
    noise_a = np.empty(total)
    noise_r = np.empty(total)
    origins = np.empty((n, 2))
    yaws = np.empty(n)
    params = np.empty((4, n))  # std_a, std_r, range_min, max_range
    for j, (sc, (x, y, yaw)) in enumerate(zip(scanners, poses, strict=True)):
        spec = sc.spec
        mount = spec.pose
        c, s = math.cos(yaw), math.sin(yaw)
        origins[j, 0] = x + c * mount.x - s * mount.y
        origins[j, 1] = y + s * mount.x + c * mount.y
        yaws[j] = yaw + mount.yaw
        a0, a1 = offsets[j], offsets[j + 1]
        sc.rng.standard_normal(out=noise_a[a0:a1])
        sc.rng.standard_normal(out=noise_r[a0:a1])
        params[:, j] = (spec.angle_std_noise, spec.range_std_noise, spec.range_min,
                        spec.max_range)
    bases = np.concatenate([sc._base for sc in scanners]) if n > 1 else scanners[0]._base
    out = np.empty(total, dtype=np.float32)
    ss = scene.segments
    _scan_batch_kernel(origins, yaws, offsets, bases, params[0], noise_a, params[1], noise_r,
                       params[2], params[3], np.asarray(own_groups, dtype=np.int64), scene._cells,
                       scene._gf, scene._gi, ss.segments, ss.starts, ss.bounds, dynamic.segments,
                       dynamic.starts, dynamic.bounds, np.empty(total), np.empty(total), out)
    return [out[offsets[j]:offsets[j + 1]] for j in range(n)]
