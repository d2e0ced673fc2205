"""Parameters of the anti-sway controller (plain Python: the FMU describes itself without numpy)."""
from dataclasses import dataclass

GRAVITY = 9.81


@dataclass
class ControllerParameters:
    m_T: float = 50.0            # trolley mass [kg]
    m_p: float = 1200.0          # payload mass [kg]
    l: float = 1.0               # cable length the controller is tuned for [m]
    g: float = GRAVITY
    x_start: float = 1.0         # [m]
    x_target: float = 13.0       # [m]
    t_start: float = 1.0         # [s]
    move_time: float = 8.0       # duration T of the unshaped reference move [s]
    shaping: int = 0             # 0 none, 1 ZV, 2 ZVD
    sway_feedback: bool = True   # LQR on x, ẋ, θ, θ̇ (else PD on x, ẋ only)
    max_position_error: float = 0.1    # Bryson's rule [m]
    max_speed_error: float = 0.5       # [m/s]
    max_swing: float = 0.01            # [rad]
    max_swing_rate: float = 0.02       # [rad/s]
    f_max: float = 5000.0        # force limit [N]
    design_step: float = 0.005   # the sampling step the gains are designed for [s]; run at it or below

    def problems(self) -> list:
        out = [f"{n} = {getattr(self, n)!r} must be > 0" for n in
               ("m_T", "m_p", "l", "g", "move_time", "f_max", "design_step", "max_position_error", "max_speed_error",
                "max_swing", "max_swing_rate") if not getattr(self, n) > 0]
        if self.shaping not in (0, 1, 2):
            out.append(f"shaping = {self.shaping!r} must be 0 (none), 1 (ZV) or 2 (ZVD)")
        return out
