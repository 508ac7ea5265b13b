"""Landing-site planners (paper Sec. III).

Stages, one module each: ``pyramid`` (variable-resolution image) -> ``masks`` (flat-area criterion:
the only stage that differs between the ``normal`` and ``protrusion`` planners) -> ``ellipse``
(error ellipses, exact safe mask) -> ``selection`` (safety / angular / distance maps, target).
``pipeline.ImagePlanner`` chains them; ``planners/`` registers ``blind``, ``normal``, ``protrusion``.
``geometry.MapGeometry`` maps the goal-up image to the world; ``figures`` and ``plan_record`` produce
the paper's figures and ``plan.json`` (the ``hopsim plan`` command itself is ``hopsim.cli_plan``).
"""
