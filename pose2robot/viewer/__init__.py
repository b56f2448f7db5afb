"""3D view of a transfer: both twins side by side, the skeleton and the arm Bezier curves.

``scene.py`` (the scene as data) <- ``build.py`` (``build_scene(transfer)``); adapters at the last step:
``meshcat_view.py`` (``MeshcatView`` on a loopback meshcat server, ``static_html(scene)``) and
``render.py`` (``render_scene(scene)``, an RGB picture on the CPU). docs/reports.md.
"""
