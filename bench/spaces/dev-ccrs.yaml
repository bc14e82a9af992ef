description: >
  Development space (not a measured case): CCRs around ccrs-50kmh-lat0m of scenarios/ccr.yaml - ego speed, lateral
  offset, placement TTC, surface. testbed search's settings are chosen here, then measured on ccrb.yaml and cut-in.yaml.
ranges:
  ego.speed_kmh: [10.0, 100.0]
  actors.target.lateral_m: [-0.9, 0.9]
  actors.target.ttc_s: [2.0, 6.0]
  conditions.surface: {choice: [dry, wet]}
