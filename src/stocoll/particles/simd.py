"""One grid point's three velocity components weighted and added in one vector operation.

The interpolations read a point-major field ``(m0, m1, m2, 4)``: a grid point's
three components and a zero pad side by side, 32 bytes (:data:`POINT_WIDTH`),
or 16 bytes stored as float32 (``numerics.field_storage``).
:func:`point_add` loads those four numbers with one vector load (a float32
point widened to float64 exactly, so the arithmetic is float64 either way) and
adds ``w u`` to three running sums with one vector multiply and one vector add.
Each lane rounds exactly as the scalar ``r_c + w * u_c`` does (a multiply, then
an add: no fused multiply-add), so the sums are those of scalar code to the
last bit; the compiler does not find this form itself (its vectoriser does
not reach down a 64-term sum).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

#: doubles per grid point of a point-major field: the three components and a zero pad
POINT_WIDTH = 4


@intrinsic
def point_add(typingctx, r0, r1, r2, w, field, index):
    """``(r0 + w u[index], r1 + w u[index + 1], r2 + w u[index + 2])``, ``u`` the C-contiguous float64
    or float32 array ``field`` read as flat and ``index`` the flat index of a grid point's first component
    (a multiple of :data:`POINT_WIDTH`; the pad ``u[index + 3]`` is read and its lane dropped). A float32
    point is widened to float64 before the multiply, so its sums are those of float64 code on the
    float32 values."""
    if not (isinstance(field, types.Array) and field.dtype in (types.float64, types.float32)
            and field.layout == "C" and isinstance(index, types.Integer)):
        return None  # Numba then reports that no signature matches
    single = field.dtype == types.float32
    result = types.UniTuple(types.float64, 3)
    sig = result(r0, r1, r2, w, field, index)

    def codegen(context, builder, signature, args):
        a0, a1, a2, weight, array, flat = args
        data = context.make_array(signature.args[4])(context, builder, array).data
        vector = ir.VectorType(ir.DoubleType(), POINT_WIDTH)
        stored = ir.VectorType(ir.FloatType(), POINT_WIDTH) if single else vector
        lane = ir.IntType(32)
        point = builder.load(builder.bitcast(builder.gep(data, [flat], inbounds=True), stored.as_pointer()),
                             align=4 if single else 8)
        if single:
            point = builder.fpext(point, vector)  # exact: every float32 is a float64
        sums = ir.Constant(vector, ir.Undefined)
        for i, a in enumerate((a0, a1, a2, ir.Constant(ir.DoubleType(), 0.0))):
            sums = builder.insert_element(sums, a, ir.Constant(lane, i))
        spread = builder.insert_element(ir.Constant(vector, ir.Undefined), weight, ir.Constant(lane, 0))
        spread = builder.shuffle_vector(spread, ir.Constant(vector, ir.Undefined),
                                        ir.Constant(ir.VectorType(lane, POINT_WIDTH), [0] * POINT_WIDTH))
        sums = builder.fadd(sums, builder.fmul(spread, point))
        out = context.get_constant_undef(result)
        for i in range(3):
            out = builder.insert_value(out, builder.extract_element(sums, ir.Constant(lane, i)), i)
        return out

    return sig, codegen
