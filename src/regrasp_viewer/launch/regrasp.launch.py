"""Every regrasp node with its shipped parameters, as scripts/run_nodes.sh starts them
(native installs: `ros2 launch regrasp_viewer regrasp.launch.py [viewer:=true] [rviz:=true]`).

NODES is the same table as run_nodes.sh's (package, executable, parameter file in the
package's share/<pkg>/config); a test keeps the two equal.
"""
import os

NODES = [
    ("regrasp_sim", "sim_node", "sim.yaml"),
    ("regrasp_perception", "perception_node", "perception.yaml"),
    ("regrasp_planner", "planner_node", "planner.yaml"),
    ("regrasp_executive", "executive_node", "executive.yaml"),
    ("regrasp_viewer", "state_publisher_node", "state_publisher.yaml"),
]
VIEWER_NODE = ("regrasp_viewer", "viewer_node", "viewer.yaml")
RVIZ_CONFIG = ("regrasp_viewer", "regrasp.rviz")


def generate_launch_description():
    from ament_index_python.packages import get_package_share_directory
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.conditions import IfCondition
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    def node(pkg, exe, cfg, **kw):
        params = os.path.join(get_package_share_directory(pkg), "config", cfg)
        return Node(package=pkg, executable=exe, parameters=[params], output="screen", **kw)

    rviz_cfg = os.path.join(get_package_share_directory(RVIZ_CONFIG[0]), "config", RVIZ_CONFIG[1])
    return LaunchDescription(
        [DeclareLaunchArgument("viewer", default_value="false", description="live 3D view in the browser"),
         DeclareLaunchArgument("rviz", default_value="false", description="RViz with config/regrasp.rviz")]
        + [node(*n) for n in NODES]
        + [node(*VIEWER_NODE, condition=IfCondition(LaunchConfiguration("viewer"))),
           Node(package="rviz2", executable="rviz2", arguments=["-d", rviz_cfg], output="screen",
                parameters=[{"use_sim_time": True}],   # TF and clouds carry the sim clock
                condition=IfCondition(LaunchConfiguration("rviz")))])
