"""The subject's box (a rectangle dragged over the camera view) and the strokes that correct
the masks made from it (painted over the camera view), in the footage's pixels.

No bpy here (the operators in operators.py feed it region coordinates), so tests check the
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


def footage_to_region(point, rect, size):
    """A footage point (u, v) in region coordinates: region_to_footage undone."""
    left, bottom, right, top = rect
    width, height = size
    return (left + point[0] * (right - left) / width, top - point[1] * (top - bottom) / height)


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
    x0, y0 = footage_to_region((box[0], box[3]), rect, size)
    x1, y1 = footage_to_region((box[2], box[1]), rect, size)
    return x0, y0, x1, y1


def drag_to_stroke(points, rect, size, radius, frame, foreground=True):
    """A stroke in the native library's form (segmentation/strokes.h) from the region points
    [(x, y), ...] a brush of `radius` region pixels went through on footage frame `frame`
    (0-based): {"frame", "points" (footage pixels, clipped to the frame), "foreground",
    "radius" (footage pixels)}. Raises ValueError with a sentence when it missed the frame."""
    left, bottom, right, top = rect
    width, height = size
    inside = [p for p in points if left <= p[0] <= right and bottom <= p[1] <= top]
    if not inside:
        raise ValueError("The stroke missed the footage; paint inside the camera frame.")
    out = []
    for p in inside:
        u, v = region_to_footage(p, rect, size)
        q = [round(min(max(u, 0.0), width), 2), round(min(max(v, 0.0), height), 2)]
        if not out or q != out[-1]:
            out.append(q)
    scale = width / (right - left)
    return {"frame": int(frame), "points": out, "foreground": bool(foreground),
            "radius": round(max(radius * scale, 0.5), 2)}


def stroke_to_region(stroke, rect, size):
    """The points [(x, y), ...] and radius in region coordinates of a footage stroke, to draw
    it."""
    pts = [footage_to_region(p, rect, size) for p in stroke["points"]]
    return pts, stroke.get("radius", 5.0) * (rect[2] - rect[0]) / size[0]


def stroke_summary(strokes):
    """One line for the panel: how many strokes of each kind, on how many frames."""
    if not strokes:
        return "No corrections painted."
    fg = sum(1 for s in strokes if s.get("foreground", True))
    frames = len({s["frame"] for s in strokes})
    n = len(strokes)
    return (f"{n} stroke{'' if n == 1 else 's'} on {frames} frame{'' if frames == 1 else 's'}: "
            f"{fg} subject, {n - fg} background")
