"""OMPL's RRT, RRT*, BFMT* and RRT-Connect as hrcplan planner plugins (see :mod:`hrcplan_ompl.planners`)."""
