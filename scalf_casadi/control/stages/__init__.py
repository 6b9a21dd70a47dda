"""The stages of ``controller_sense``, one module each (:class:`~scalf_casadi.stage.Stage`);
``control/sense.py`` lists them in order and wires them."""
