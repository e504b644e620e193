"""What the engines share: the time grid (:mod:`.timing`), the growth watch and wall
clock (:mod:`.watch`), the arm bodies of the paper's plant (:mod:`.point`, :mod:`.joint`),
the energies of a team (:mod:`.energy`), and the up-front budget and number checks
(:mod:`.budget`)."""
