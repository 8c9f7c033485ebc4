"""The vehicle model and controller of docs/vehicle_model.md and docs/controller.md written again in NumPy.

An independent second implementation: the tests compare the compiled model
with it, and bench/bench_control.py integrates it with scipy's solve_ivp as the
peer of offroad's CVODE closed loop. Written from the equations, not from the
C++ code: the frames are built as rotation matrices R_phi R_theta and R_psi.
"""
from __future__ import annotations

import math

import numpy as np


def frames(fx, fy, psi):
    """Rows i_T, j_T, k_T of T = R_phi R_theta, and i_B, j_B, with phi = asin(fy / N), theta = atan(-fx)."""
    n = math.sqrt(1 + fx * fx + fy * fy)
    phi, theta = math.asin(fy / n), math.atan(-fx)
    r_theta = np.array([[math.cos(theta), 0, -math.sin(theta)], [0, 1, 0], [math.sin(theta), 0, math.cos(theta)]])
    r_phi = np.array([[1, 0, 0], [0, math.cos(phi), math.sin(phi)], [0, -math.sin(phi), math.cos(phi)]])
    t = r_phi @ r_theta
    i_t, j_t, k_t = t
    i_b = math.cos(psi) * i_t + math.sin(psi) * j_t
    j_b = -math.sin(psi) * i_t + math.cos(psi) * j_t
    return phi, theta, i_t, j_t, k_t, i_b, j_b


def kinematics(state, d, wheelbase):
    """d = (z, fx, fy, fxx, fxy, fyy). Returns a dict of the model's quantities."""
    x, y, psi, v, delta = state
    _, fx, fy, fxx, fxy, fyy = d
    phi, theta, i_t, j_t, k_t, i_b, j_b = frames(fx, fy, psi)
    e = math.cos(delta) * i_b + math.sin(delta) * j_b
    e_perp = -math.sin(delta) * i_b + math.cos(delta) * j_b
    rdot = v * e
    xd, yd = rdot[0], rdot[1]
    theta_dot = -(fxx * xd + fxy * yd) / (1 + fx * fx)
    n = math.sqrt(1 + fx * fx + fy * fy)
    fyd = fxy * xd + fyy * yd
    nd = (fx * (fxx * xd + fxy * yd) + fy * fyd) / n
    phi_dot = (fyd * n - fy * nd) / n**2 / math.cos(phi)
    omega_t = phi_dot * i_t + theta_dot * math.cos(phi) * j_t - theta_dot * math.sin(phi) * k_t
    psi_dot = np.dot(rdot - wheelbase * np.cross(omega_t, i_b), j_b) / wheelbase
    omega_b = omega_t + psi_dot * k_t
    return dict(phi=phi, theta=theta, i_t=i_t, j_t=j_t, k_t=k_t, i_b=i_b, j_b=j_b, e=e, e_perp=e_perp, rdot=rdot,
                phi_dot=phi_dot, theta_dot=theta_dot, omega_t=omega_t, omega_b=omega_b, psi_dot=psi_dot)


def control(state, k, d, desired, k1, k2):
    """(a_T, gamma) of the feedback-linearising law; desired = (r_d, r_d_dot, r_d_ddot) horizontal."""
    x, y, psi, v, delta = state
    _, fx, fy, fxx, fxy, fyy = d
    (xd_, yd_), (vxd, vyd), (axd, ayd) = desired
    xdot, ydot = k["rdot"][0], k["rdot"][1]
    ax = axd + k1 * (vxd - xdot) + k2 * (xd_ - x)
    ay = ayd + k1 * (vyd - ydot) + k2 * (yd_ - y)
    az = fx * ax + fy * ay + fxx * xdot**2 + 2 * fxy * xdot * ydot + fyy * ydot**2
    w = np.array([ax, ay, az]) - np.cross(k["omega_b"], k["rdot"])
    m = np.array([[math.cos(delta), math.sin(delta)], [-math.sin(delta) / v, math.cos(delta) / v]])
    a_t, gamma = m @ np.array([np.dot(k["i_b"], w), np.dot(k["j_b"], w)])
    return a_t, gamma


def rhs(t, state, surface_eval, desired_at, wheelbase, k1, k2):
    """dy/dt of the closed loop; surface_eval(x, y) -> (z, fx, fy, fxx, fxy, fyy); desired_at(t) -> (r, v, a)."""
    d = surface_eval(state[0], state[1])
    k = kinematics(state, d, wheelbase)
    a_t, gamma = control(state, k, d, desired_at(t), k1, k2)
    return np.array([k["rdot"][0], k["rdot"][1], k["psi_dot"], a_t, gamma])
