# The person scenarios of the recovery table (issue 10 item 6), one per execution of
# config/compositions/sim_lab_perturb_safety.yaml (all from the same start): a PERSON entry publishes
# perturbation/events (PERTURB_PERSON, name = the entry's), and the scene_camera starts the scene's person of that name
# (person_triggers). The safety monitor slows and holds the arm; held is not a stop, so the arm is expected to ride
# through: resume by itself after the person left (hysteresis, dwell) and converge. duration_s: the person's time in the
# scene (config/scenes/perturb_person.yaml), from which the time to re-converge counts.
#   pbd recovery --composition config/compositions/sim_lab_perturb_safety.yaml --schedule config/perturbations/recovery_person.yaml
name: recovery_person
events:
  # execution 0: nobody (the baseline, with the monitor running)
  - name: person_walk_in
    execution: 1
    kind: person
    at: { time_s: 0.0 }
    duration_s: 3.8
  - name: person_reach
    execution: 2
    kind: person
    at: { time_s: 0.0 }
    duration_s: 5.7
