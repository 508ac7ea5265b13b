"""The rover's map across hops (between perception and planning): every flight's cloud fused into one.

Entry: :func:`hopsim.mapping.fused.fuse_flight`. ``mapping.mode=last_flight`` keeps the paper's per-hop
map (each hop plans on its last flight alone).
"""
