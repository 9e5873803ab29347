"""The closed forms against mechanics written separately here.

Two independent routes, as the paper checked its analysis against ADAMS:

1. Energy (Lagrangian) balance along a trajectory, frictionless pad: the
   limb's kinetic and potential energies are computed from positions only
   (vectors, norms) and differentiated numerically in time; the torque on the
   arm follows from  d(T + U)/dt = C_m β̇ − M α̇ − c ṡ².
2. A planar force balance of the limb with the pad force split into a normal
   and a tangential part (friction), built from 2-D vectors and cross products,
   with β̈ and ṡ from finite differences of the positions.
"""

import math

import numpy as np
import pytest

from isocorrect import Kinematics, Model
from isocorrect.units import G

E, PHI, LE = 0.1, math.radians(110), 0.4
M_LIMB, L_G, I_LIMB = 4.5, 0.2, 0.3
K, C, ALPHA0 = 800.0, 60.0, math.radians(-45)


def trajectory(n=4001, duration=2.0):
    """A non-isokinetic motion (α̈ ≠ 0) so every term is exercised."""
    t = np.linspace(0, duration, n)
    alpha = -1.2 + 0.9 * np.sin(1.7 * t) + 0.25 * t
    alpha_dot = 0.9 * 1.7 * np.cos(1.7 * t) + 0.25
    alpha_ddot = -0.9 * 1.7**2 * np.sin(1.7 * t)
    return t, alpha, alpha_dot, alpha_ddot


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def positions(alpha):
    pad = LE * np.stack([np.cos(alpha), np.sin(alpha)])
    centre = E * LE * np.array([[math.cos(PHI)], [math.sin(PHI)]])
    rel = pad - centre
    s = np.linalg.norm(rel, axis=0)
    beta = np.unwrap(np.arctan2(rel[1], rel[0]))
    return pad, centre, rel, s, beta


def test_energy_balance_reproduces_closed_form_forward_model():
    t, alpha, ad, add = trajectory()
    cm = 40 + 25 * np.sin(3 * t)
    _, _, _, s, beta = positions(alpha)
    s0 = positions(np.array([ALPHA0]))[3][0]
    beta_dot = np.gradient(beta, t, edge_order=2)
    s_dot = np.gradient(s, t, edge_order=2)
    energy = 0.5 * I_LIMB * beta_dot**2 + M_LIMB * G * L_G * np.sin(beta) + 0.5 * K * (s - s0) ** 2
    d_energy = np.gradient(energy, t, edge_order=2)
    m_energy = (cm * beta_dot - C * s_dot**2 - d_energy) / ad

    model = Model("offset+gravity+inertia+strap", E=E, phi_deg=math.degrees(PHI),
                  arm_length_m=LE, limb_mass_kg=M_LIMB, limb_com_m=L_G,
                  limb_inertia_kgm2=I_LIMB, gravity_model="none", strap_k_n_per_m=K,
                  strap_c_ns_per_m=C, strap_angle_deg=math.degrees(ALPHA0))
    m_model = model.forward(Kinematics(alpha, ad, add, t), cm)
    inner = slice(10, -10)
    ok = np.abs(ad[inner]) > 0.2  # the balance divides by α̇
    assert np.max(np.abs(m_energy[inner][ok] - m_model[inner][ok])) < 2e-3


@pytest.mark.parametrize("f", [0.3, 0.7])
def test_force_balance_with_friction_reproduces_closed_form(f):
    t, alpha, ad, add = trajectory()
    cm = 60 * np.cos(2.3 * t) + 10  # changes sign: both signs of Q and of α̇ occur
    pad, centre, rel, s, beta = positions(alpha)
    e = rel / s                      # unit vector joint centre -> pad, along the limb
    n = np.stack([-e[1], e[0]])      # normal to the limb
    beta_ddot = np.gradient(np.gradient(beta, t, edge_order=2), t, edge_order=2)
    s_dot = np.gradient(s, t, edge_order=2)
    weight = M_LIMB * G * L_G * np.cos(beta)
    # moment balance about the joint centre: I β̈ = C_m + (s e) × (F_n n) − m g l_G cos β
    f_n = (I_LIMB * beta_ddot - cm + weight) / s
    f_t = f * np.abs(f_n) * np.tanh(s_dot / 1e-3)   # friction on the limb, along e
    force_on_limb = f_n * n + f_t * e
    m_vector = cross(pad, -force_on_limb)            # torque of the limb on the arm about O_e

    model = Model("offset+gravity+inertia+friction", E=E, phi_deg=math.degrees(PHI),
                  arm_length_m=LE, limb_mass_kg=M_LIMB, limb_com_m=L_G,
                  limb_inertia_kgm2=I_LIMB, gravity_model="none", friction_coef=f,
                  friction_stick_m_s=1e-3)
    m_model = model.forward(Kinematics(alpha, ad, add, t), cm)
    inner = slice(10, -10)
    assert np.max(np.abs(m_vector[inner] - m_model[inner])) < 2e-3


def test_power_balance_frictionless_offset_only():
    t, alpha, ad, add = trajectory()
    cm = 80 * np.sin(t) + 5
    model = Model("offset", E=0.17, phi_deg=-30, arm_length_m=0.35)
    kin = Kinematics(alpha, ad, add, t)
    m = model.forward(kin, cm)
    beta_dot = model.geometry(alpha).V * ad
    assert np.allclose(m * ad, cm * beta_dot, rtol=1e-12, atol=1e-12)
    # and against β̇ from finite differences of the exact atan2 limb angle
    beta = np.unwrap(np.arctan2(np.sin(alpha) - 0.17 * math.sin(math.radians(-30)),
                                np.cos(alpha) - 0.17 * math.cos(math.radians(-30))))
    fd = np.gradient(beta, t, edge_order=2)
    assert np.max(np.abs(m * ad - cm * fd)[5:-5]) < 1e-3


def test_friction_lowers_concentric_and_raises_eccentric_readings():
    alpha = np.linspace(-1.5, 0.0, 500)
    base = Model("offset", E=0.1, phi_deg=110)
    fric = Model("offset+friction", E=0.1, phi_deg=110, friction_coef=0.5)
    sliding = np.abs(np.sin(alpha - math.radians(110))) > 0.05
    for speed in (+1.0, -1.0):
        kin = Kinematics.constant_velocity(alpha, speed)
        for cm in (+50.0, -50.0):
            r0, r1 = base.forward(kin, cm), fric.forward(kin, cm)
            concentric = cm * speed > 0
            delta = (np.abs(r1) - np.abs(r0))[sliding]
            if concentric:
                assert np.all(delta < 0)
            else:
                assert np.all(delta > 0)


def test_friction_vanishes_in_isometric_holds():
    alpha = np.linspace(-1.5, 0.0, 50)
    kin = Kinematics.static(alpha)
    a = Model("offset+friction", E=0.1, phi_deg=110, friction_coef=0.7).forward(kin, 50)
    b = Model("offset", E=0.1, phi_deg=110).forward(kin, 50)
    assert np.allclose(a, b)


def test_components_add_up_to_the_reading():
    t, alpha, ad, add = trajectory(n=500)
    model = Model("offset+gravity+inertia+strap+friction", E=0.12, phi_deg=80,
                  limb_mass_kg=4, strap_k_n_per_m=400, strap_c_ns_per_m=40, friction_coef=0.4,
                  limb_inertia_kgm2=0.25)
    parts = model.components(Kinematics(alpha, ad, add, t), 30.0)
    total = parts["muscle_torque_nm"] + sum(v for k, v in parts.items()
                                            if k.startswith("contribution_"))
    assert np.allclose(total, parts["reading_nm"], atol=1e-10)
