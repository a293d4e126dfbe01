"""Print the lock file of the running venv: real (.dist-info) distributions only.

Not ``pip freeze``: the ROS wheels also drop ``*.egg-info`` directories of their inner Python
packages (``rclpy``, ``action_msgs`` ...) into site-packages; those are no PyPI distributions.
"""

import importlib.metadata as md

SKIP = {"pip", "setuptools", "amrdock", "amrdock-ros", "amrdock_ros"}
rows = sorted(
    {
        f"{d.metadata['Name']}=={d.version}"
        for d in md.distributions()
        if str(getattr(d, "_path", "")).endswith(".dist-info") and d.metadata["Name"] not in SKIP
    },
    key=str.lower,
)
print("# Exact pins of the ROS 2 venv (.venv-ros): ros2/requirements.in + amrdock's dependencies.")
print("# Regenerate with `make ros-lock` (from .dist-info distributions only, never pip freeze: the")
print("# ROS wheels drop *.egg-info dirs of names that are no PyPI distributions).")
print("\n".join(rows))
