# Initial long-term memory of the bootstrap experiment (paper section 4.2): only the
# cognitive drives, each with its innate goal and the innate exploration policy. The push
# and grasp utility models (and the policies that follow them) are learned during the run
# and written to the LTM; export them (python -m services.ltm.tool export) to seed the next run.
# Format: docs/contract.md section 7 ("memory files").
format: motive-ltm
version: 1
doc: bootstrap - novelty and effectance only

drives:
  - {name: novelty, kind: cognitive, doc: "once-interesting: trajectory-buffer novelty"}
  - {name: effectance, kind: cognitive, doc: "temporarily-interesting: world-model prediction error"}

goals:
  - id: G1
    name: novel_state_achieved
    predicate: "novelty > 0.5"  # internal scalar of the motivation service
  - id: G2
    name: unmodelled_state_achieved
    predicate: "prediction_error > 0.3"  # internal scalar of the motivation service

policies:
  - {id: explore, name: explore, skill: explore, doc: "random / novelty-driven exploration"}

edges:
  - {src: novelty, dst: G1}
  - {src: effectance, dst: G2}

contexts:
  - {goal: G1, policy: explore, successes: 1}
  - {goal: G2, policy: explore, successes: 1}
