"""The physics: the exact geometry of an offset joint centre, the arm's motion, the model with
its forward and exact inverse maps (and its Jacobian), one module per physical effect, and the
virtual ergometer.

- :mod:`.geometry`: limb angle β(α), velocity ratio V, the pad's slide s(α) (closed forms);
- :mod:`.kinematics`: α, α̇, α̈ of a session (:class:`Kinematics`);
- :mod:`.model`: :class:`Model`, effects composed by name, forward and inverse maps;
  :mod:`.jacobian` its derivatives with respect to the parameters;
- :mod:`.effects`: the catalogue (offset, gravity, inertia, strap, friction, sensor effects)
  and the plug-in loader;
- :mod:`.simulation`: virtual sessions with any mix of effects and a known truth.

The formulas: docs/physics.md.
"""
