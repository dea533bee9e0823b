# Initial long-term memory of the operational experiment (paper section 4.3, Fig. 8,
# Tables 2 and 3). Loaded by the LTM into an empty memory with `seed:` in its config
# (services/ltm/config.py) or `python -m services.ltm.tool seed --db DB this-file`.
# Format: docs/contract.md section 7 ("memory files"). Expressions: motive/expr.py, over the
# percept scalars of docs/contract.md section 4 plus the motivation's internal scalars
# (services/motivation/spec.py INTERNAL_SCALARS: novelty, prediction_error, ...).
#
# Edges go from the parent (drive or goal) to the sub-goal: the direction in which
# activation propagates (Fig. 8). Choices where the paper is silent are commented.
format: motive-ltm
version: 1
doc: Fig. 8 drive-goal graph, Table 2 policies, Table 3 goals

drives:  # by reference; the specs (functions, coefficients) live in the motivation's drive config
  - {name: task, kind: operational, doc: "1 - assembled * in_storage, reset when satisfied"}
  - {name: human, kind: operational, doc: "thumbs-up gesture sensor, only while a human is present"}
  - {name: energy, kind: operational, doc: "ambient light"}
  - {name: novelty, kind: cognitive, doc: "once-interesting: trajectory-buffer novelty"}
  - {name: effectance, kind: cognitive, doc: "temporarily-interesting: world-model prediction error"}

goals:
  - id: G1
    name: novel_state_achieved
    # choice: a state whose novelty against the trajectory buffer exceeds 0.7 (internal
    # scalar). The goal is unavailable while its predicate holds; at 0.5 it held about half
    # the time (the novelty drive, 1 - novelty, sits at 0.3-0.5 while the robot works), so
    # when the bricks ran out a barely active energy drive (0.1 at light 0.46) asked for
    # light before novelty could take over (4.3.4)
    predicate: "novelty > 0.7"
  - id: G2
    name: unmodelled_state_achieved
    # choice: an effect the world model did not predict (internal scalar prediction_error)
    predicate: "prediction_error > 0.3"
  - id: G3
    name: human_present
    # choice: the human who answers a request for help (badge 3) is present. With
    # "human_present > 0.5" G3 already held while an operator stood there, so after the
    # button's removal an energy drive that rose during the collector's visit could not ask
    # for light until the collector left (Fig. 10, seed 5 shifted), and in the dark it could
    # not ask at all while an operator stayed; the operators answer no requests
    predicate: "helper_present > 0.5"
  - id: G4
    name: light_switch_pushed
    # the switch turns the lamp on: the ambient light jumps up
    predicate: "delta(light) > 0.1"
    target: {object: button}
    contexts:
      - {expr: "button_present > 0.5", reason: "the button has been removed"}
      # the robot cannot find the switch in the dark: its sight-guided skills need light
      # (services/policies SkillConfig.min_light, 0.15); then asking a human (G3) is left.
      # Without it an energy drive that took control too late pressed in the dark, failed,
      # and never asked (G4 outranks G3 while the button is there): dark for the rest of
      # the run (Fig. 9 case e with the verifier, Fig. 10 seed 3 shifted)
      - {expr: "light > 0.15", reason: "too dark to find the switch"}
  - id: G5
    name: assembled_piece_in_basket
    predicate: "delta(pieces_in_basket) > 0.5"
    target: {object: assembled_piece, place: basket}
    contexts:
      - {expr: "human_present > 0.5", reason: "no human is present"}
      - expr: "collector_present > 0.5 or verifier_present < 0.5"
        reason: "the verification operator, not the collector, is the one present"
      - {expr: "assembled_in_gripper > 0.5 and basket_present > 0.5", reason: "no assembled piece in the gripper or no basket"}
  - id: G6
    name: gripper_holding_piece_towards
    # gripper_towards_human: perception's FK says the gripper is held up towards the humans
    predicate: "assembled_in_gripper > 0.5 and verifier_present > 0.5 and gripper_towards_human > 0.5"
    target: {object: assembled_piece, human: verifier}
    contexts:
      - {expr: "human_present > 0.5", reason: "no human is present"}
      - expr: "verifier_present > 0.5 or collector_present < 0.5"
        reason: "the collection operator, not the verifier, is the one present"
      - {expr: "assembled_in_gripper > 0.5", reason: "no assembled piece in the gripper"}
  - id: G7
    name: assembled_piece_in_storage
    predicate: "delta(pieces_in_storage) > 0.5"
    target: {object: assembled_piece, place: storage_area}
    contexts:
      - {expr: "brick_to_assemble > 0.5 or holding > 0.5 or assembled > 0.5", reason: "no brick on the table and the gripper is empty"}
      # reachability (choice): the piece is stored from the gripper (put) or pushed from the table
      - {expr: "assembled_in_gripper > 0.5 or assembled > 0.5", reason: "no assembled piece outside the storage area"}
  - id: G8
    name: piece_in_gripper
    predicate: "piece_in_gripper > 0.5"
    target: {object: brick}
    contexts:
      - {expr: "brick_to_assemble > 0.5 or holding > 0.5 or assembled > 0.5", reason: "no brick on the table and the gripper is empty"}
      # two conditions, not one: the robot's own body state (a free gripper) apart from the
      # world's (a brick on the table), so the sub-goal rule can tell a refill that came while
      # the robot held a piece from the put-down that completed the unlocking (learning.py)
      - {expr: "gripper_free > 0.5", reason: "the gripper is not free"}
      - {expr: "brick_to_assemble > 0.5", reason: "no brick for the next step is on the table"}
  - id: G9
    name: piece_in_assembly_area
    # choice: reached by each brick put there: the green one (it appears in the area), then the
    # orange one on top of it (the pair becomes an assembled piece)
    predicate: "delta(piece_in_assembly_area) > 0.5 or delta(assembled) > 0.5"
    target: {object: brick, place: assembly_area}
    contexts:
      - {expr: "brick_to_assemble > 0.5 or holding > 0.5 or assembled > 0.5", reason: "no brick on the table and the gripper is empty"}
      - {expr: "piece_in_gripper > 0.5", reason: "no brick in the gripper"}
  - id: G10
    name: gripper_is_free
    predicate: "gripper_free > 0.5"
    contexts:
      - {expr: "brick_to_assemble > 0.5 or holding > 0.5 or assembled > 0.5", reason: "no brick on the table and the gripper is empty"}
      - {expr: "holding > 0.5", reason: "the gripper holds nothing"}
  - id: G11
    name: assembled_piece_in_gripper
    predicate: "assembled_in_gripper > 0.5"
    target: {object: assembled_piece}
    contexts:
      - {expr: "brick_to_assemble > 0.5 or holding > 0.5 or assembled > 0.5", reason: "no brick on the table and the gripper is empty"}
      # an assembled piece to pick up: outside the storage area, or a stored one for an operator
      - expr: "gripper_free > 0.5 and (assembled > 0.5 or ((verifier_present > 0.5 or collector_present > 0.5) and pieces_in_storage > 0.5))"
        reason: "no assembled piece to pick up"

policies:  # Table 2, plus the cognitive side's exploration and utility-model following
  - {id: grasp_object, name: grasp_object, skill: grasp_object}
  - {id: ask_nicely, name: ask_nicely, skill: ask_nicely, params: {text: "Could somebody help me, please?"}}
  - {id: put_object_in, name: put_object_in, skill: put_object_in}
  - {id: push_object, name: push_object, skill: push_object}
  - {id: show_object, name: show_object, skill: show_object}
  - {id: press_object, name: press_object, skill: press_object}
  - {id: explore, name: explore, skill: explore, doc: "random / novelty-driven exploration"}
  # model_id "": the executive follows the utility model of the selected goal, if it has one
  - {id: follow_utility_model, name: follow_utility_model, skill: utility_model}

edges:  # Fig. 8 (solid arrows); the dashed G8 -> G3 is learned during the run, not seeded
  - {src: novelty, dst: G1}
  - {src: effectance, dst: G2}
  - {src: energy, dst: G4}
  - {src: energy, dst: G3}
  - {src: human, dst: G5}
  - {src: human, dst: G6}
  - {src: task, dst: G7}
  - {src: G5, dst: G11}
  - {src: G6, dst: G11}
  - {src: G7, dst: G11}
  # the assembly chain: an assembled piece (G11) needs the bricks assembled in the assembly
  # area (G9), which needs a brick in the gripper (G8), which needs a free gripper (G10)
  - {src: G11, dst: G9}
  - {src: G9, dst: G8}
  - {src: G8, dst: G10}

contexts:  # which policy reached which goal (designer priors: one success each, any context)
  - {goal: G1, policy: explore, successes: 1}
  - {goal: G2, policy: follow_utility_model, successes: 1}
  - {goal: G2, policy: explore, successes: 1}
  - {goal: G3, policy: ask_nicely, successes: 1}
  - {goal: G4, policy: push_object, successes: 1}
  - {goal: G4, policy: press_object, successes: 1}
  - {goal: G5, policy: put_object_in, successes: 1}
  - {goal: G6, policy: show_object, successes: 1}
  - {goal: G7, policy: put_object_in, successes: 1}
  - {goal: G7, policy: push_object, successes: 1}
  - {goal: G8, policy: grasp_object, successes: 1}
  - {goal: G9, policy: put_object_in, successes: 1}
  - {goal: G10, policy: put_object_in, successes: 1}
  - {goal: G11, policy: grasp_object, successes: 1}
