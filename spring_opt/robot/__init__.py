"""Multi-joint robots (issue 20): a URDF chain driven joint by joint as the single joint is
(urdf.py, model.py), biarticular springs (springs.py), joint tasks (task.py) and evaluation."""
