"""The browser app of `refground app`: `app.ui.app.RobotApp` and the parts it puts on screen."""
