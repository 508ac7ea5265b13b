"""Landing-site planners (paper Sec. III).

Stages, one module each: ``pyramid`` (variable-resolution image) -> ``masks`` (flat-area criterion:
the only stage that differs between the ``normal`` and ``protrusion`` planners) -> ``ellipse``
(error ellipses, exact safe mask) -> ``selection`` (safety / angular / distance maps, target).
``pipeline.ImagePlanner`` chains them; ``planners/`` registers ``blind``, ``normal``, ``protrusion``.
``geometry.MapGeometry`` maps the goal-up image to the world; ``figures``, ``plan_cli`` and
``scoring`` produce the paper's figures, ``hopsim plan`` output and ground-truth scores.
"""
