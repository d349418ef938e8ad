class Ros2Backend: pass
