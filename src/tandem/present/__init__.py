"""What a person looks at: figures (:mod:`tandem.present.plots` for the paper engines,
:mod:`tandem.present.carry` for a MuJoCo carry, :mod:`tandem.present.team` for N arms,
:mod:`tandem.present.sweep` for sweep maps), ``report.html`` (:mod:`tandem.present.report`)
and the video (:mod:`tandem.present.video`).

They draw arrays that a run already computed and compute no physics."""
