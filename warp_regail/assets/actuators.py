"""MJCF actuators -> a DOF's servo maxima (kp_max, kd_max) and torque limit, and the maxima inferred for
DOFs driven only by torque: the part of `reader.MjcfReader` that reads <actuator>, a mixin over the
reader's joints, hinges and problem lists."""

from __future__ import annotations

import numpy as np

from .mjcf import AttributeReader, Element

# Servo maxima of a DOF driven only by torque (motor, general, velocity): the bundled humanoid's ratios, i.e.
# kp_max saturates the torque limit SERVO_SATURATION_RAD off target and kd_max = SERVO_DAMPING_RATIO_S · kp_max.
SERVO_SATURATION_RAD = 0.4
SERVO_DAMPING_RATIO_S = 0.1


class ActuatorReader(AttributeReader):
    """read_actuator and infer_servos of `MjcfReader`, which sets the attributes they use (defaults, joints,
    hinges, skipped, dropped, drop_unsupported, servo_inferred)."""

    def read_actuator(self, element: Element):
        """position: kp, kv are the servo maxima; velocity: kv is kd_max; general: a position servo when
        gainprm[0] = −biasprm[1] (kp, kv = −biasprm[2]), else a motor of gain gainprm[0]; motor and the
        torque-only kinds give the torque limit (forcerange, else gear · gain · |ctrlrange|), and
        infer_servos the maxima."""
        if element.tag not in ("position", "velocity", "motor", "general"):
            raise self.error(element, f"actuator <{element.tag}> is not supported (position, velocity, motor or general)")
        attrs = self.defaults.attributes(element)
        self.check_attributes(element, attrs)
        target = attrs.get("joint")
        if target in self.skipped:
            return
        if "tendon" in attrs:
            if self.drop_unsupported:
                self.dropped.append(f"{element.where(self.path)}: left out (an actuator on tendon '{attrs['tendon']}')")
                return
            raise self.error(element, f"an actuator on tendon '{attrs['tendon']}': tendons are not simulated (remove it, "
                                      "or `train.py convert` the file)")
        if target not in self.hinges:
            raise self.error(element, f"actuator on unknown joint '{target}' (ball joints are driven per hinge: name_x, name_y, name_z)")
        index, k, _ = self.hinges[target]
        joint = self.joints[index]
        gear = float(self.floats(element, attrs, "gear", None, [1.0])[0])
        gain = 1.0
        kp, kv = {"position": (float(attrs.get("kp", 1.0)), float(attrs.get("kv", 0.0))),
                  "velocity": (0.0, float(attrs.get("kv", 1.0)))}.get(element.tag, (0.0, 0.0))
        if element.tag == "general":
            if attrs.get("dyntype", "none") != "none" or attrs.get("gaintype", "fixed") != "fixed":
                raise self.error(element, "a <general> actuator with activation dynamics or a non-fixed gain has no servo "
                                          "reading: use <position kp kv> or <motor>")
            gains = np.concatenate([self.floats(element, attrs, "gainprm", None, [1.0]), np.zeros(3)])
            bias = np.concatenate([self.floats(element, attrs, "biasprm", None, [0.0]), np.zeros(3)])
            gain = gains[0]
            if attrs.get("biastype", "none") == "affine":
                if bias[0] != 0 or not np.isclose(gains[0], -bias[1]):
                    raise self.error(element, "an affine <general> actuator is read as a position servo only when "
                                              "biasprm = '0 -kp -kv' and gainprm = 'kp': use <position kp kv> or <motor>")
                kp, kv, gain = gains[0], -bias[2], 1.0
            elif attrs.get("biastype", "none") != "none":
                raise self.error(element, f"biastype='{attrs['biastype']}' has no servo reading: use <position> or <motor>")
        if kp or kv:
            if gear != 1.0:
                raise self.error(element, f"gear must be 1 on a {element.tag} servo")
            if kp < 0 or kv < 0:
                raise self.error(element, f"kp={kp} and kv={kv} must be non-negative")
            joint.stiffness_max[k], joint.damping_max[k] = kp, kv
        if "forcerange" in attrs and attrs.get("forcelimited", "auto") != "false":
            low, high = self.floats(element, attrs, "forcerange", 2)
            if low > high:
                raise self.error(element, f"forcerange min {low} > max {high}")
            joint.torque_limit[k] = max(abs(low), abs(high))
        elif element.tag in ("motor", "general") and not kp and "ctrlrange" in attrs:
            joint.torque_limit[k] = abs(gear * gain) * np.abs(self.floats(element, attrs, "ctrlrange", 2)).max()

    def infer_servos(self):
        """DOFs with a torque limit and no servo stiffness (motor, velocity, torque-only general): kp_max =
        τ_max / SERVO_SATURATION_RAD, kd_max = SERVO_DAMPING_RATIO_S · kp_max unless the file gives kv; a
        servo without a torque limit saturates by the same rule, τ_max = SERVO_SATURATION_RAD · kp_max."""
        unlimited = []
        for joint in self.joints:
            for k, name in enumerate(joint.dof_names):
                if joint.stiffness_max[k] > 0:
                    if joint.torque_limit[k] == 0:
                        joint.torque_limit[k] = SERVO_SATURATION_RAD * joint.stiffness_max[k]
                        unlimited.append(name)
                    continue
                self.servo_inferred.append(name)
                if joint.torque_limit[k] > 0:
                    joint.stiffness_max[k] = joint.torque_limit[k] / SERVO_SATURATION_RAD
                    if joint.damping_max[k] == 0:
                        joint.damping_max[k] = SERVO_DAMPING_RATIO_S * joint.stiffness_max[k]
        if unlimited:
            self.warnings.append(f"{self.path}: {len(unlimited)} servos have no forcerange ({', '.join(unlimited[:4])}"
                                 f"{', …' if len(unlimited) > 4 else ''}): torque limit = kp_max · {SERVO_SATURATION_RAD} rad")
        if self.servo_inferred:
            passive = [n for j in self.joints for k, n in enumerate(j.dof_names) if j.stiffness_max[k] == 0]
            self.warnings.append(
                f"{self.path}: {len(self.servo_inferred)} DOFs have no position servo: kp_max = torque limit / "
                f"{SERVO_SATURATION_RAD} rad, kd_max = {SERVO_DAMPING_RATIO_S} s · kp_max"
                + (f"; {len(passive)} have no torque limit either and stay passive ({', '.join(passive[:4])}"
                   f"{', …' if len(passive) > 4 else ''}): give forcerange, or `convert --kp-max --kd-max --torque-max`"
                   if passive else ""))
