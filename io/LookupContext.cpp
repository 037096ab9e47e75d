#include "io/LookupContext.h"

namespace dsm {

void LookupContext::reset()
{
    mMapId = 0;
    mCursors.fill(CursorSlot());
    mTiles.fill(TileSlot());
    for (std::shared_ptr<const DeepTile>& held : mHeld) {
        held.reset();
    }
    mSweptEpoch = 0;
    mRetired.clear();
    mLevels.clear();
    for (std::unique_ptr<LookupContext>& face : mFaces) {
        face.reset();
    }
}

int LookupContext::heldTiles() const
{
    int n = static_cast<int>(mRetired.size());
    for (const std::shared_ptr<const DeepTile>& held : mHeld) {
        n += held ? 1 : 0;
    }
    return n;
}

} // namespace dsm
