"""Robot models shared by the planner's unit tests (built once per session)."""
import numpy as np
import pytest


@pytest.fixture(scope="session")
def urdf():
    from regrasp_common.core.robot import talos_urdf
    return talos_urdf()


@pytest.fixture(scope="session")
def srdf():
    from regrasp_common.core.robot import talos_srdf
    return talos_srdf()


@pytest.fixture(scope="session")
def planner(urdf, srdf):
    from regrasp_planner.core.planner import Planner
    return Planner(urdf, srdf)


@pytest.fixture(scope="session")
def robot(planner):
    return planner.robot


@pytest.fixture(scope="session")
def grippers(planner):
    return planner.grippers


def _box_cloud(size, n=1500, seed=0):
    import trimesh
    pts, _ = trimesh.sample.sample_surface(trimesh.creation.box(extents=size), n, seed=seed)
    return np.asarray(pts)


@pytest.fixture(scope="session")
def box_cloud():
    """Factory: box_cloud(size, n=1500, seed=0) -> surface points of a centered box."""
    return _box_cloud
