// The test side's patches that make npm vda-5050-lib 1.4.0's vehicles follow VDA 5050 2.0 where
// the library departs from it (docs/vda5050.md "Readings"). The station's messages are never
// changed: the vehicle is made to read and say what 2.0 says.
//  - instantActions: 2.0 carries the list under `actions`, the library reads only the 1.1 key
//    `instantActions` (and drops the message otherwise): each inbound instantActions message is
//    given the 1.1 key before the library's validator sees it.
//  - connection: the library publishes ONLINE once, at its start; after a reconnection it says
//    nothing, so its last will (CONNECTIONBROKEN, retained) would stand. A 2.0 vehicle is ONLINE
//    whenever it is connected: the patch publishes ONLINE (retained) at every reconnection.
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const { Topic } = require('vda-5050-lib');

/// Patches a started AgvController (uses the library's internals `_dispatchMessage` and `_mqtt`,
/// both of version 1.4.0; the tests fail if they are gone).
export function conform(controller) {
  const dispatch = controller._dispatchMessage;
  if (typeof dispatch !== 'function' || !controller._mqtt) {
    throw new Error('vda-5050-lib internals changed: update tests/vda5050/conform.mjs');
  }
  controller._dispatchMessage = (topic, payload) => {
    if (topic.endsWith('/instantActions')) {
      const m = JSON.parse(payload.toString());
      if ('actions' in m && !('instantActions' in m)) {
        m.instantActions = m.actions;
        delete m.actions;
        payload = Buffer.from(JSON.stringify(m));
      }
    }
    return dispatch.call(controller, topic, payload);
  };
  controller._mqtt.on('connect', () => {
    controller.publish(Topic.Connection, { connectionState: 'ONLINE' }, { retainMessage: true })
      .catch(() => {});
  });
}

/// Ends the vehicle's broker connection without a DISCONNECT (as a cable pulled): the broker
/// sends its last will; the library reconnects after its `reconnectPeriod`.
export function breakConnection(controller) {
  controller._mqtt.stream.destroy();
}
