"""Data: recordings, expert datasets, the published-archive reader and the simulator of human pairs.

Teacher–learner recordings: the file format, validation, resampling, board mapping, and the
derivation of expert transitions (the stage ``recordings ──record-import──▶ expert dataset``).

A recording is a table (CSV or Parquet, the same columns) with one row per sample; see
``docs/recordings.md`` for the full description and an example. Required columns:

=====================  ======  ==================================================================
``session``            str     a recording session (one pair of subjects in one role assignment)
``trial``              int     trial number within the session; (session, trial) names a trial
``time``               float   seconds, strictly increasing within a trial
``teacher_x/_y``       float   teacher's cursor, workspace units
``learner_x/_y``       float   learner's cursor, workspace units
``target_x/_y``        float   the true target cursor, workspace units
``modality``           str     HH, LL, HL or LH (first letter: stiffness on the teacher), constant
                               within a trial
``teacher_subject``    str     who played the teacher (the partner without visual noise)
``learner_subject``    str     who played the learner (the partner with visual noise)
=====================  ======  ==================================================================

Optional: ``teacher_phi``, ``learner_phi`` (orientation, rad), ``force_teacher_x/_y``,
``force_learner_x/_y`` (measured forces) and ``synthetic`` (bool, true for simulated data). Other
columns are ignored. Rows are counted from 1 in messages (the CSV header line is not a row).

The import: every trial is resampled to ``steps + 1`` samples on a uniform time grid from its
first to its last sample (linear interpolation, :func:`numpy.interp`), mapped onto the board by a
:class:`Calibration`, clipped (teacher and learner to [3, 57], the target to [4, 56]) and rounded;
then each step t < ``steps`` gives one expert transition: observation (Υ, Λ, Ψ)(t) / 60 and action
Υ(t+1) − Υ(t) in board units. ``steps = 250`` (the paper's "250 step-long trajectory") gives 250
transitions from 251 samples, like one FC episode of 250 steps.

The recordings stage is split by job: :mod:`~conbots_cli.data.recording_format` (columns, reading,
writing), :mod:`~conbots_cli.data.trials` (trials and resampling),
:mod:`~conbots_cli.data.board_mapping` (calibration, board mapping, expert transitions) and
:mod:`~conbots_cli.data.import_writer` (the import folder, :func:`import_recording`). The other
modules: :mod:`~conbots_cli.data.expert` (expert datasets), :mod:`~conbots_cli.data.sax` (the
published archive reader) and :mod:`~conbots_cli.data.simulate` (the simulator of human pairs).
"""
