"""Footage with exact ground truth, rendered by Blender (scripts/render_groundtruth).

Plain modules (numpy only, testable outside Blender): options, creature, camera, textures,
meshseq, groundtruth, pngio. Blender-side: blender_scene, and render_main.py, the script that
`blender -b --python` runs. Output layout: README.md beside this file.
"""
