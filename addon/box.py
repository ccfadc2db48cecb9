"""The subject's box: a rectangle dragged over the camera view, in the footage's pixels.

No bpy here (the operator in operators.py feeds it region coordinates), so tests check the
arithmetic without a window.

Region coordinates are Blender's: pixels from the region's bottom-left corner, y up. Footage
pixels are continuous with (0, 0) the top-left corner of the frame and y down (the native
library's convention), so the whole of a 854x480 frame is (0, 0, 854, 480).
"""


def frame_rect(corners):
    """(left, bottom, right, top) of the camera frame in the region, from its four projected
    corners [(x, y), ...] (any order; None where a corner is behind the view)."""
    pts = [c for c in corners if c is not None]
    if len(pts) != 4:
        raise ValueError("The camera's frame is not in view; look through the camera (Numpad 0).")
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    left, right, bottom, top = min(xs), max(xs), min(ys), max(ys)
    if right - left < 1 or top - bottom < 1:
        raise ValueError("The camera's frame is too small in this view to mark the subject on.")
    return left, bottom, right, top


def region_to_footage(point, rect, size):
    """A region point (x, y) in footage pixels (u right, v down), given the camera frame's
    rect (left, bottom, right, top) in the region and the footage's size (width, height)."""
    left, bottom, right, top = rect
    width, height = size
    u = (point[0] - left) / (right - left) * width
    v = (top - point[1]) / (top - bottom) * height
    return u, v


def drag_to_box(start, end, rect, size):
    """The box (x0, y0, x1, y1) in footage pixels of a drag from start to end (region points),
    clipped to the frame. Raises ValueError with a sentence when it covers nothing."""
    width, height = size
    (ua, va), (ub, vb) = region_to_footage(start, rect, size), region_to_footage(end, rect, size)
    x0, x1 = sorted((min(max(ua, 0.0), width), min(max(ub, 0.0), width)))
    y0, y1 = sorted((min(max(va, 0.0), height), min(max(vb, 0.0), height)))
    if x1 - x0 < 2 or y1 - y0 < 2:
        raise ValueError("The rectangle covers nothing of the footage; drag it around the subject "
                         "inside the camera frame.")
    return x0, y0, x1, y1


def box_to_region(box, rect, size):
    """The corners (x0, y0, x1, y1) in region coordinates of a footage box, to draw it."""
    left, bottom, right, top = rect
    width, height = size
    sx, sy = (right - left) / width, (top - bottom) / height
    return left + box[0] * sx, top - box[3] * sy, left + box[2] * sx, top - box[1] * sy
