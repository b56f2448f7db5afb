"""Synthetic training images for the vision stage: a posed human body rendered by a small CPU rasteriser.

One concept per module: ``camera`` (pinhole model), ``raster`` (triangle painter), ``body`` (segment
geometry of a posed body), ``poses`` (mocap and sampled poses on the twin's proportions), ``appearance``
(textures, backgrounds, occluders, image noise), ``generate`` (one sample, the in-process generator, shards).
"""
