"""Camera-based obstacle avoidance (thesis section 4.6): from the head camera's image to footsteps around obstacles.

Layers, each a module of one job (``docs/vision.md``):

- :mod:`.camera_model`: the camera in the world (pose by forward kinematics, projection, back-projection);
- :mod:`.detect`: the colour rule, contours and each blob's foot line in the image;
- :mod:`.obstacle_map`: the occupancy grid of the floor, fused from every frame;
- :mod:`.path`: a path for the walking frame around the mapped obstacles;
- :mod:`.avoid`: the algorithm that walks there in segments, replanning between them;
- :mod:`.clearance`: how close the soles came to the boxes, on simulator truth (the success figure).
"""
