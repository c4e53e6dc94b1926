// An OPC UA client nobody here wrote (node-opcua) against the cell's server: Basic256Sha256 SignAndEncrypt, a user
// name and password; browses the PackML object, reads the state machines, subscribes, calls a method. Prints JSON.
// usage: node opcua_client.js <endpoint> <user> <password> <method: "" | Step | Hold>
const {
  OPCUAClient, MessageSecurityMode, SecurityPolicy, UserTokenType, AttributeIds, makeBrowsePath, TimestampsToReturn,
} = require("node-opcua-client");

async function main() {
  const [url, userName, password, method] = process.argv.slice(2);
  const out = { ok: false };
  const client = OPCUAClient.create({
    applicationName: "panel-cell-node-test", securityMode: MessageSecurityMode.SignAndEncrypt,
    securityPolicy: SecurityPolicy.Basic256Sha256, endpointMustExist: false,
    connectionStrategy: { maxRetry: 2, initialDelay: 200, maxDelay: 1000 },
  });
  try {
    await client.connect(url);
    const endpoints = await client.getEndpoints();
    out.endpoints = endpoints.map((e) => `${e.securityPolicyUri.split("#")[1]}/${MessageSecurityMode[e.securityMode]}`);
    let session;
    try {
      session = await client.createSession({ type: UserTokenType.UserName, userName, password });
    } catch (err) {
      out.session_error = String(err.message).split("\n")[0];
      return out;
    }
    const ns = await session.readNamespaceArray();
    const p = ns.indexOf("http://opcfoundation.org/UA/PackML/"), c = ns.indexOf("urn:panel-cell");
    const machine = `/${c}:PanelCell/${p}:BaseStateMachine`;
    const paths = {
      base: `${machine}.CurrentState`, machine: `${machine}/${p}:MachineState.CurrentState`,
      execute: `${machine}/${p}:MachineState/${p}:ExecuteState.CurrentState`,
      number: `${machine}/${p}:MachineState/${p}:ExecuteState.CurrentState.Number`,
      step: `/${c}:PanelCell/${c}:CurrentStep`, result: `/${c}:PanelCell/${c}:LastCommandResult`,
    };
    const ids = {};
    for (const [k, rel] of Object.entries(paths)) {
      const r = await session.translateBrowsePath(makeBrowsePath("ObjectsFolder", rel));
      ids[k] = r.targets && r.targets.length ? r.targets[0].targetId : null;
    }
    const read = async (k) => (await session.read({ nodeId: ids[k], attributeId: AttributeIds.Value })).value.value;
    out.base = (await read("base")).text;
    out.machine = (await read("machine")).text;
    out.execute = (await read("execute")).text;
    out.number = await read("number");
    const sub = await session.createSubscription2({ requestedPublishingInterval: 100, publishingEnabled: true });
    const item = await sub.monitor({ nodeId: ids.execute, attributeId: AttributeIds.Value },
      { samplingInterval: 100, queueSize: 10 }, TimestampsToReturn.Both);
    out.notified = await new Promise((resolve) => {
      const timer = setTimeout(() => resolve(null), 5000);
      item.on("changed", (v) => { clearTimeout(timer); resolve(v.value.value.text); });
    });
    if (method) {
      const root = await session.translateBrowsePath(makeBrowsePath("ObjectsFolder", `/${c}:PanelCell`));
      const where = method === "Step" ? `/${c}:PanelCell/${c}:Step`
        : `${machine}/${p}:MachineState/${p}:ExecuteState/${p}:${method}`;
      const m = await session.translateBrowsePath(makeBrowsePath("ObjectsFolder", where));
      const owner = method === "Step" ? root.targets[0].targetId
        : (await session.translateBrowsePath(makeBrowsePath("ObjectsFolder", `${machine}/${p}:MachineState/${p}:ExecuteState`))).targets[0].targetId;
      try {
        const r = await session.call({ objectId: owner, methodId: m.targets[0].targetId, inputArguments: [] });
        out.call = r.statusCode.name;
      } catch (err) {  // refused for the whole request (a service fault), as a viewer's call is
        out.call = (String(err.message).match(/Bad\w+/) || [String(err.message)])[0];
      }
      out.result = await read("result");
    }
    await sub.terminate();
    await session.close();
    out.ok = true;
  } catch (err) {
    out.error = String(err && err.message || err).split("\n")[0];
  } finally {
    await client.disconnect();
  }
  return out;
}

main().then((out) => { process.stdout.write(JSON.stringify(out) + "\n"); process.exit(0); });
