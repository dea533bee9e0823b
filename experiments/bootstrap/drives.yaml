# Drives of the bootstrap experiment (paper section 4.2): only the two cognitive drives,
# "weighed equally". Same functions as in experiments/operational/drives.yaml.
version: 1
doc: Bootstrap - novelty and effectance only, equal coefficients
drives:
  novelty:
    kind: cognitive
    need: once-interesting states
    # cgD_o = 1 - Nov (trajectory buffer M 20, N 25 candidates, n 0.5)
    input: novelty
    function: {type: linear, slope: -1.0, offset: 1.0}
    coefficient: 1.0   # equal to effectance (4.2: "their drive functions are weighed equally")
    regulation: {type: heterostatic, floor: 0.05, reduced_delta: 0.5}
  effectance:
    kind: cognitive
    need: temporarily-interesting states
    # Fig. 6-left: ~0 when the world model predicts the effect, rising with the error e
    # e: the latest prediction error, or the error related to a virtual goal not mastered yet
    # (services/motivation/effectance.py), so the drive stays up until the goal is learned
    input: "max(prediction_error, virtual_error)"
    function: {type: logistic, k: 12.0, x0: 0.3}
    virtual_goals: true   # 4.2: an unpredicted effect becomes a virtual goal (push, grasp)
    coefficient: 1.0
    regulation: {type: heterostatic, floor: 0.01, reduced_delta: 0.4}
