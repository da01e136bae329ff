# A user parameter file (passed through unchanged by <param from>).
/**:
  ros__parameters:
    seed: 7
