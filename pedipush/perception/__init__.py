"""Perception: stair + ground segmentation, clutter clusters, stair-aligned boxes, movable primitives.

Entry point: ``pedipush.perception.pipeline.Perception.process(frame, robot_points)``. This
package's ``__init__`` imports nothing heavy (the config loads ``perception.settings``).
"""
